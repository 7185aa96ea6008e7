/*
 * bench_core.c - `make bench`: ns per road-load evaluation and us per 0-100 km/h computation
 * on the quad-suv preset. Prints figures; asserts nothing.
 */
#include "api_spec.h"
#include "veh.h"

#include <stdio.h>
#include <string.h>
#include <time.h>

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(void)
{
    api_spec spec;
    api_error err;
    const char *text = "{\"preset\": \"quad-suv\"}";
    if (api_spec_parse(text, strlen(text), &spec, &err)) {
        fprintf(stderr, "bench: %s\n", err.message);
        return 1;
    }
    veh_params p;
    api_spec_vehicle_params(&spec, &p);
    const long n_rl = 20000000;
    double sink = 0.0;
    double t0 = now_s();
    for (long i = 0; i < n_rl; i++) {
        veh_road_load rl;
        veh_road_load_eval(&p, 1.0 + (double)(i % 4000) * 0.01, 0.01, &rl);
        sink += veh_road_load_total_n(&rl);
    }
    double t1 = now_s();
    printf("road load evaluation: %.2f ns (%ld calls)\n", (t1 - t0) / (double)n_rl * 1e9, n_rl);

    const veh_simple_drive d = {2, 200.0, 80000.0, 1675.5, 10.5, 0.98, 0.36};
    const veh_envelope env = {veh_simple_drive_torque_nm, &d, veh_simple_drive_torque_nm, &d,
                              veh_simple_drive_speed_max_m_s(&d)};
    const int n_acc = 2000;
    t0 = now_s();
    for (int i = 0; i < n_acc; i++) {
        veh_accel_run r;
        veh_accel_time(&p, &env, 0.0, 100.0 / 3.6, &r, NULL);
        sink += r.time_s;
    }
    t1 = now_s();
    printf("0-100 km/h computation: %.1f us (%d runs, adhesion-limited start)\n",
           (t1 - t0) / n_acc * 1e6, n_acc);
    api_spec_free(&spec);
    return sink > 0.0 ? 0 : 1;
}
