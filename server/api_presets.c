/*
 * api_presets.c - the built-in presets as JSON text, looked up by kind and name. Every value
 * and its source is in docs/presets.md. A preset may name other presets ("preset" keys are
 * resolved by api_spec.c exactly as in a user's spec).
 * Thread-safety: immutable data; reentrant.
 */
#include "api_presets.h"

#include <string.h>

#define NMC_OCV                                                                                    \
    "\"ocv_v\": {\"soc\": [0, 0.1, 0.25, 0.5, 0.75, 0.9, 1], "                                     \
    "\"value\": [3.50, 3.57, 3.63, 3.71, 3.93, 4.08, 4.19]}"

static const api_preset presets[] = {
    {"quad-suv", API_KIND_VEHICLE,
     "Mid-size SUV with four identical on-board 80 kW PMSM drivetrains (the thesis' car)",
     "{\"name\": \"quad-suv\","
     " \"vehicle\": {\"mass_kg\": 2250, \"payload_kg\": 0, \"wheel_radius_m\": 0.36,"
     "  \"wheelbase_m\": 2.66, \"cg_to_front_m\": 1.30, \"cg_height_m\": 0.60, \"track_m\": 1.62,"
     "  \"drag_coefficient\": 0.35, \"frontal_area_m2\": 2.55, \"rolling_resistance\": 0.010,"
     "  \"road_load\": null, \"wheel_inertia_kgm2\": 1.1, \"adhesion\": 0.9,"
     "  \"air_density_kg_m3\": 1.2, \"aux_power_w\": 300},"
     " \"front\": {\"layout\": \"independent\", \"drivetrain\": {\"preset\": \"pmsm-80kw\"}},"
     " \"rear\": {\"layout\": \"independent\", \"drivetrain\": {\"preset\": \"pmsm-80kw\"}},"
     " \"battery\": {\"preset\": \"quad-suv-pack\"}}"},
    {"model3-awd", API_KIND_VEHICLE,
     "Tesla Model 3 Long Range AWD: induction motor front, PMSM rear, EPA coast-down road load",
     "{\"name\": \"model3-awd\","
     " \"vehicle\": {\"mass_kg\": 1928, \"payload_kg\": 0, \"wheel_radius_m\": 0.334,"
     "  \"wheelbase_m\": 2.875, \"cg_to_front_m\": 1.524, \"cg_height_m\": 0.46, \"track_m\": 1.58,"
     "  \"drag_coefficient\": null, \"frontal_area_m2\": null, \"rolling_resistance\": null,"
     "  \"road_load\": {\"a_n\": 156, \"b_n_per_mps\": 0.86, \"c_n_per_mps2\": 0.329},"
     "  \"wheel_inertia_kgm2\": 1.0, \"adhesion\": 0.9, \"air_density_kg_m3\": 1.2,"
     "  \"aux_power_w\": 300, \"speed_limit_kmh\": 233},"
     " \"front\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"model3-front\"}},"
     " \"rear\": {\"layout\": \"axle\", \"drivetrain\": {\"preset\": \"model3-rear\"}},"
     " \"battery\": {\"preset\": \"model3-lr-pack\"}}"},
    {"pmsm-80kw", API_KIND_DRIVETRAIN,
     "80 kW / 200 N m permanent-magnet drivetrain, IGBT inverter, ratio 10.5",
     "{\"motor\": {\"technology\": \"pmsm\", \"peak_torque_nm\": 200, \"peak_power_w\": 80000,"
     "  \"max_speed_rpm\": 16000, \"continuous_torque_nm\": 100, \"continuous_power_w\": 40000,"
     "  \"rotor_inertia_kgm2\": 0.03, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 10.5, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"im-80kw", API_KIND_DRIVETRAIN,
     "80 kW / 200 N m induction-machine drivetrain, IGBT inverter, ratio 10.5",
     "{\"motor\": {\"technology\": \"im\", \"peak_torque_nm\": 200, \"peak_power_w\": 80000,"
     "  \"max_speed_rpm\": 15000, \"continuous_torque_nm\": 100, \"continuous_power_w\": 40000,"
     "  \"rotor_inertia_kgm2\": 0.05, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 10.5, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"srm-80kw", API_KIND_DRIVETRAIN,
     "80 kW / 200 N m switched-reluctance drivetrain, IGBT inverter, ratio 10.5",
     "{\"motor\": {\"technology\": \"srm\", \"peak_torque_nm\": 200, \"peak_power_w\": 80000,"
     "  \"max_speed_rpm\": 16000, \"continuous_torque_nm\": 100, \"continuous_power_w\": 40000,"
     "  \"rotor_inertia_kgm2\": 0.035, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 10.5, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"model3-front", API_KIND_DRIVETRAIN,
     "Tesla Model 3 AWD front drive unit: induction motor 163 N m / 137 kW, ratio 9",
     "{\"motor\": {\"technology\": \"im\", \"peak_torque_nm\": 163, \"peak_power_w\": 137000,"
     "  \"max_speed_rpm\": 18000, \"continuous_torque_nm\": 80, \"continuous_power_w\": 60000,"
     "  \"rotor_inertia_kgm2\": 0.04, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"igbt-400v\"},"
     " \"gearbox\": {\"ratio\": 9.0, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"model3-rear", API_KIND_DRIVETRAIN,
     "Tesla Model 3 rear drive unit: PMSM 330 N m / 194 kW, SiC inverter, ratio 9",
     "{\"motor\": {\"technology\": \"pmsm\", \"peak_torque_nm\": 330, \"peak_power_w\": 194000,"
     "  \"max_speed_rpm\": 18000, \"continuous_torque_nm\": 160, \"continuous_power_w\": 80000,"
     "  \"rotor_inertia_kgm2\": 0.04, \"losses\": {\"model\": \"physical\"}},"
     " \"inverter\": {\"preset\": \"sic-800v\"},"
     " \"gearbox\": {\"ratio\": 9.0, \"mesh_efficiency\": 0.98, \"spin_loss_nm\": [0.04, 3.5e-5],"
     "  \"decoupler\": false, \"inertia_kgm2\": 0.005}}"},
    {"igbt-400v", API_KIND_INVERTER,
     "Two-level IGBT inverter, MODEL.md 2.2 defaults at 400 V / 450 A", "{\"model\": \"igbt\"}"},
    {"sic-800v", API_KIND_INVERTER, "Two-level SiC MOSFET inverter, characterised at 800 V / 400 A",
     "{\"model\": \"sic\"}"},
    {"quad-suv-pack", API_KIND_BATTERY, "96s4p NMC pouch cells of 50 Ah: 72.6 kWh, 346 kg of cells",
     "{\"cells_series\": 96, \"cells_parallel\": 4, \"cell_capacity_ah\": 50, \"cell_mass_kg\": "
     "0.9,"
     " \"soc_initial\": 0.9, " NMC_OCV ","
     " \"r0_ohm\": {\"soc\": [0, 0.2, 0.5, 0.8, 1], \"value\": [0.0020, 0.0014, 0.0012, 0.0012, "
     "0.0013]}}"},
    {"model3-lr-pack", API_KIND_BATTERY,
     "96s46p cylindrical 2170 NMC cells of 4.8 Ah: 80.1 kWh, 300 kg of cells",
     "{\"cells_series\": 96, \"cells_parallel\": 46, \"cell_capacity_ah\": 4.8, \"cell_mass_kg\": "
     "0.068,"
     " \"soc_initial\": 0.9, " NMC_OCV ","
     " \"r0_ohm\": {\"soc\": [0, 0.2, 0.5, 0.8, 1], \"value\": [0.032, 0.024, 0.020, 0.020, "
     "0.022]},"
     " \"max_charge_c_rate\": 1.5}"},
};

static const char *const kind_names[] = {"vehicle", "drivetrain", "inverter", "battery"};

const char *api_preset_kind_name(api_preset_kind k)
{
    return k < sizeof kind_names / sizeof kind_names[0] ? kind_names[k] : "unknown";
}

size_t api_preset_count(void)
{
    return sizeof presets / sizeof presets[0];
}

const api_preset *api_preset_at(size_t i)
{
    return i < api_preset_count() ? &presets[i] : NULL;
}

const api_preset *api_preset_find(const char *name)
{
    for (size_t i = 0; name && i < api_preset_count(); i++)
        if (strcmp(presets[i].name, name) == 0)
            return &presets[i];
    return NULL;
}
