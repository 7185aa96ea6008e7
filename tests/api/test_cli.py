#!/usr/bin/env python3
"""CLI contract (DESIGN.md "The contract"): names, JSON shapes, exit codes and errors of
`evtorque cycles`, `presets`, `perf` and `schema`. Expected figures are recomputed here from
the cycle CSVs and from closed forms, not taken from the program.
Run by pytest (ctest): EVTORQUE is the binary, EVTORQUE_ROOT the project root."""
import csv, json, math, os, subprocess, sys, tempfile

from harness import check

EVT, ROOT = os.environ["EVTORQUE"], os.environ["EVTORQUE_ROOT"]
TMP = tempfile.mkdtemp(prefix="evtorque-cli-")


def run(args, stdin=None):
    r = subprocess.run([EVT] + args, input=stdin, capture_output=True, text=True, timeout=60)
    return r.returncode, r.stdout, r.stderr


def run_json(args, stdin=None):
    rc, out, err = run(args, stdin)
    check(rc == 0, "evtorque %s exit %d: %s" % (" ".join(args), rc, err[:200]))
    return json.loads(out) if rc == 0 else None


def spec_file(spec):
    fd, path = tempfile.mkstemp(suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(spec, f)
    return path


SCHEMAS = os.path.join(ROOT, "schema")


def conforms(v, s, path="", errs=None):
    errs = [] if errs is None else errs
    if "$ref" in s:
        return errs  # the spec echo: checked by decoding it again elsewhere
    t = s.get("type")
    ts = t if isinstance(t, list) else [t]
    kind = ("null" if v is None else "boolean" if isinstance(v, bool) else "number" if isinstance(v, (int, float))
            else "string" if isinstance(v, str) else "array" if isinstance(v, list) else "object")
    if t and kind not in ts:
        errs.append("%s: %s, schema says %s" % (path, kind, t))
        return errs
    if kind == "object":
        for k in s.get("required", []):
            if k not in v:
                errs.append("%s: %s missing" % (path, k))
        for k, x in v.items():
            if k in s.get("properties", {}):
                conforms(x, s["properties"][k], path + "/" + k, errs)
    if kind == "array" and "items" in s:
        for i, x in enumerate(v[:50]):
            conforms(x, s["items"], "%s/%d" % (path, i), errs)
    return errs


# cycles: every CSV shipped is built in, with the trapezoid distance of the file itself
def test_cycles():
    listing = run_json(["cycles"])
    names = sorted(os.path.splitext(f)[0] for f in os.listdir(os.path.join(ROOT, "cycles"))
                   if f.endswith(".csv"))
    check(sorted(c["name"] for c in listing) == names, "cycles lists every CSV")
    for c in listing:
        with open(os.path.join(ROOT, "cycles", c["name"] + ".csv")) as f:
            rows = [(float(r["time_s"]), float(r["speed_kmh"])) for r in csv.DictReader(f)]
        dist = sum(0.5 * (rows[k][1] + rows[k + 1][1]) / 3.6 * (rows[k + 1][0] - rows[k][0])
                   for k in range(len(rows) - 1)) / 1000
        check(abs(c["distance_km"] - dist) < 1e-9 * dist, "%s distance" % c["name"])
        check(c["duration_s"] == rows[-1][0] - rows[0][0], "%s duration" % c["name"])
        check(abs(c["max_speed_kmh"] - max(v for _, v in rows)) < 1e-9, "%s max" % c["name"])
        check("time_s" not in c, "listing has no arrays")
    one = run_json(["cycles", "wltc_class3b"])
    for key in ("name", "duration_s", "distance_km", "max_speed_kmh", "mean_speed_kmh", "time_s",
                "speed_kmh"):
        check(key in one, "cycles NAME has %s" % key)
    check(len(one["time_s"]) == 1801 and len(one["speed_kmh"]) == 1801, "wltc arrays")
    rc, out, _ = run(["cycles", "wltc_class3b", "--csv"])
    check(rc == 0 and out.startswith("time_s,speed_kmh\n") and len(out.splitlines()) == 1802, "csv")
    rc, _, err = run(["cycles", "jc08"])
    check(rc == 2 and "wltc_class3b" in err, "unknown cycle lists the choices")
    user = os.path.join(TMP, "hill.csv")
    with open(user, "w") as f:
        f.write("time_s,speed_kmh,grade_pct\n0,0,0\n10,36,5\n20,36,5\n30,0,0\n")
    u = run_json(["cycles", user])
    check(abs(u["distance_km"] - 0.2) < 1e-12, "user CSV distance 50 + 100 + 50 m")
    check(u["grade_pct"][1] == 5 and u["idle_s"] == 0, "user CSV grade kept")
    with open(user, "w") as f:
        f.write("time_s,speed_kmh\n0,0\n1,-3\n")
    rc, _, err = run(["cycles", user])
    check(rc == 2 and "/cycle/csv/speed_kmh/1" in err, "bad user CSV names the sample: " + err)


# presets
def test_presets():
    plist = run_json(["presets"])
    pnames = {p["name"]: p["kind"] for p in plist}
    for n, k in (("quad-suv", "vehicle"), ("model3-awd", "vehicle"), ("pmsm-80kw", "drivetrain"),
                 ("im-80kw", "drivetrain"), ("srm-80kw", "drivetrain"), ("igbt-400v", "inverter"),
                 ("sic-800v", "inverter")):
        check(pnames.get(n) == k, "preset %s of kind %s" % (n, k))
    q = run_json(["presets", "quad-suv"])
    check(q["vehicle"]["mass_kg"] == 2250 and q["front"]["drivetrain"]["motor"]["technology"] == "pmsm",
          "quad-suv preset resolved")
    rc, _, err = run(["presets", "nope"])
    check(rc == 2 and "not_found" in err, "unknown preset")


# perf: model3-awd is capped by its 233 km/h limiter; quad-suv by motor speed
def test_perf():
    m3 = run_json(["perf", "-"], stdin='{"preset": "model3-awd"}')
    check(m3["top_speed_kmh"] == 233 and m3["limited_by"]["top_speed"] == "speed_limiter", "limiter")
    for key in ("top_speed_kmh", "accel_0_100_s", "accel_0_100_m", "accel_80_120_s", "gradeability",
                "start_grade_pct", "braking_100_0_m", "spec"):
        check(key in m3, "perf has %s" % key)
    check([g["speed_kmh"] for g in m3["gradeability"]] == [10, 30, 60, 100], "default grade speeds")
    qs = run_json(["perf", spec_file({"preset": "quad-suv"})])
    vmax = 16000 * 2 * math.pi / 60 * 0.36 / 10.5 * 3.6
    check(abs(qs["top_speed_kmh"] - vmax) < 1e-9 * vmax, "quad-suv top speed = w_max r / i")
    check(qs["limited_by"]["top_speed"] == "motor_speed", "quad-suv limited by motor speed")
    # braking at mu = 0.9 with road load helping: below v^2 / (2 mu g) = 43.70 m
    check(40 < qs["braking_100_0_m"] < (100 / 3.6) ** 2 / (2 * 0.9 * 9.80665), "braking distance")
    slow = run_json(["perf", spec_file({"preset": "quad-suv", "front": {"drivetrain": {
        "motor": {"max_speed_rpm": 4000, "peak_power_w": 40000}}}, "rear": {"layout": "none"}})])
    check(slow["accel_0_100_s"] is None and slow["limited_by"]["accel_0_100"] == "unreachable",
          "unreachable 0-100 is null")


# losses: shapes, the polynomial passed through exactly, one entry per distinct drivetrain
def test_losses():
    VEH = {"mass_kg": 2000, "wheel_radius_m": 0.3, "wheelbase_m": 2.7, "cg_to_front_m": 1.3,
           "cg_height_m": 0.5, "drag_coefficient": 0.3, "frontal_area_m2": 2.2, "rolling_resistance": 0.01}
    terms = [[0, 0, 100.0], [1, 0, 0.3], [0, 2, 0.01], [1, 2, 1e-5]]
    ideal = {"motor": {"peak_torque_nm": 300, "peak_power_w": 60000, "max_speed_rpm": 12000,
                       "losses": {"model": "polynomial", "terms": terms}},
             "inverter": {"model": "ideal"},
             "gearbox": {"ratio": 8, "mesh_efficiency": 1.0, "spin_loss_nm": [0, 0]}}
    out = run_json(["losses", spec_file({"vehicle": VEH, "front": {"layout": "axle", "drivetrain": ideal}})])
    check(len(out["drivetrains"]) == 1 and out["drivetrains"][0]["axles"] == ["front", "rear"],
          "identical front and rear: one map")
    dt0 = out["drivetrains"][0]
    nv, nt = len(dt0["speed_kmh"]), len(dt0["wheel_torque_nm"])
    check(nv == 61 and nt == 61 and dt0["wheel_torque_nm"][30] == 0, "61 x 61 grid with zero torque")
    check(abs(dt0["speed_kmh"][-1] - 12000 * 2 * math.pi / 60 * 0.3 / 8 * 3.6) < 1e-9, "grid to top speed")
    worst, nulls = 0.0, 0
    for i, v in enumerate(dt0["speed_kmh"]):
        wm = v / 3.6 / 0.3 * 8
        env = dt0["envelope_wheel_torque_nm"][i]
        for j, t in enumerate(dt0["wheel_torque_nm"]):
            got = dt0["loss_w"][i][j]
            if got is None:
                nulls += 1
                check(t > env * (1 + 1e-9) or -t > dt0["envelope_generating_wheel_torque_nm"][i] * (1 + 1e-9)
                      or i == nv - 1, "null only outside the envelope")
                continue
            tm = abs(t) / 8
            want = sum(k * wm ** a * tm ** b for a, b, k in terms)
            worst = max(worst, abs(got - want) / want)
            check(got == dt0["loss_w_by_component"]["motor"][i][j], "all loss in the motor")
    check(worst < 1e-12 and nulls > 0, "polynomial through an ideal chain (worst %.1e)" % worst)
    # the motor's own map: rpm x N m to the ratings, its efficiency from the polynomial by hand
    m = dt0["motor"]
    check(len(m["speed_rpm"]) == 61 and len(m["torque_nm"]) == 61 and abs(m["speed_rpm"][-1] - 12000) < 1e-9
          and m["torque_nm"][0] == -300 and m["torque_nm"][-1] == 300 and m["torque_nm"][30] == 0,
          "motor map: 61 x 61 over 0..12000 rpm and -300..300 N m")
    worst_m, cells = 0.0, 0
    for i, n in enumerate(m["speed_rpm"]):
        w = n * 2 * math.pi / 60
        for j, t in enumerate(m["torque_nm"]):
            e = m["efficiency"][i][j]
            inside = abs(t) <= min(300, 60000 / w if w else 1e9) * (1 - 1e-9) and i < 60
            if not inside or t == 0 or w == 0:
                continue
            loss = sum(k * w ** a * abs(t) ** b for a, b, k in terms)
            p = t * w
            want = p / (p + loss) if p > 0 else (-p - loss) / -p
            if want <= 0:
                check(e is None, "generating below its losses: no efficiency")
                continue
            cells += 1
            worst_m = max(worst_m, abs(e - want))
            check(abs(m["loss_w"][i][j] - loss) <= 1e-9 * loss, "motor map loss")
    check(cells > 1000 and worst_m < 1e-12, "motor efficiency = P / (P + loss) over %d cells (worst %.1e)" % (cells, worst_m))
    mixed = run_json(["losses", spec_file({"preset": "model3-awd"})])
    check([d["axle"] for d in mixed["drivetrains"]] == ["front", "rear"], "two distinct drivetrains")
    check(mixed["drivetrains"][0]["derived_motor_parameters"]["pole_pairs"] == 2, "IM front")
    check(mixed["drivetrains"][1]["derived_motor_parameters"]["pole_pairs"] == 4, "PMSM rear")
    q = run_json(["losses", spec_file({"preset": "quad-suv"})])["drivetrains"][0]
    k100 = min(range(61), key=lambda i: abs(q["speed_kmh"][i] - 100))
    check(q["idle_loss_w"][k100] > 100, "PMSM idle at 100 km/h costs magnet iron loss")
    ok = all(e is None or 0 < e <= 1 for row in q["efficiency"] for e in row)
    check(ok, "efficiencies in (0, 1]")
    rc, _, err = run(["losses", spec_file({"preset": "quad-suv", "front": {"layout": "none"}, "rear": {"layout": "none"}})])
    check(rc == 2 and "no_drivetrain" in err, "no drivetrain at all is refused")


# measured maps arrive with holes: null cells outside the envelope and at 0 rpm are accepted and
# filled by the documented rule (the nearest measured loss along speed at the same torque): the
# same map with those cells written out by hand by that rule gives the same results
def test_efficiency_table_with_holes():
    rpm = [0, 2000, 4000, 8000, 12000]
    tq = [-250, -100, 0, 100, 250]
    w = [n * 2 * math.pi / 60 for n in rpm]
    def eff_at(i, t):
        return round(0.80 + 0.12 * (1 - abs(abs(t) - 120) / 250) * min(1, rpm[i] / 6000), 4)
    def loss(e, p):  # efficiency to loss, as docs/drivetrain.md states it
        return p * (1 / e - 1) if p > 0 else -p * (1 - e)
    holes, filled = [[None] * 5], [[0.9] * 5]  # 0 rpm: undefined either way
    for i in range(1, 5):
        hr, fr = [], []
        for j, t in enumerate(tq):
            if abs(t) * w[i] > 80000:  # beyond 80 kW: not measured
                hr.append(None)
                k = max(n for n in range(1, i) if abs(t) * w[n] <= 80000)  # the nearest measured row
                l = loss(eff_at(k, t), t * w[k])
                p = t * w[i]
                fr.append(p / (p + l) if p > 0 else 1 - l / -p)
            else:
                hr.append(eff_at(i, t))
                fr.append(eff_at(i, t))
        holes.append(hr)
        filled.append(fr)
    def spec(eff):
        dt = {"motor": {"peak_torque_nm": 250, "peak_power_w": 80000, "max_speed_rpm": 12000,
                        "losses": {"model": "efficiency_table", "speed_rpm": rpm, "torque_nm": tq,
                                   "efficiency": eff}}}
        return {"preset": "quad-suv", "cycle": "udds", "strategies": ["ED", "OPT"],
                "front": {"drivetrain": dt}, "rear": {"drivetrain": dt}}
    a = run_json(["simulate", spec_file(spec(holes))])
    b = run_json(["simulate", spec_file(spec(filled))])
    for k in ("ED", "OPT"):
        x, y = a["results"][k]["battery_energy_wh"], b["results"][k]["battery_energy_wh"]
        check(abs(x - y) < 1e-9 * y, "%s: holes filled by the rule (%.9g Wh, by hand %.9g)" % (k, x, y))
    empty = spec([[None] * 5] * 5)
    rc, _, stderr = run(["simulate", spec_file(empty)])
    err = json.loads(stderr)["error"]
    check(rc == 2 and err["code"] == "hole" and err["path"].endswith("/efficiency"),
          "a table of nulls only is refused: %s" % err)


# a drive-unit map (motor, inverter and gearing measured together, as benchmarks publish them):
# the motor's efficiency table with an ideal inverter and an ideal gearbox; a constant 90 % map
# gives the whole drivetrain exactly 90 %, motoring and generating, wherever the interpolation
# stays off the cells next to zero torque and zero speed (there the efficiency formula says
# nothing and the loss comes from the neighbours): the loss P (1/0.9 - 1) is bilinear in
# speed and torque, so the table's bilinear interpolation gives it exactly
def test_drive_unit_map():
    rpm, tq = [0, 4000, 8000, 12000], [-250, -100, 0, 100, 250]
    edu = {"motor": {"peak_torque_nm": 250, "peak_power_w": 80000, "max_speed_rpm": 12000,
                     "losses": {"model": "efficiency_table", "speed_rpm": rpm, "torque_nm": tq,
                                "efficiency": [[0.9] * 5 for _ in rpm]}},
           "inverter": {"model": "ideal"}, "gearbox": {"ratio": 9, "mesh_efficiency": 1.0, "spin_loss_nm": [0, 0]}}
    d = run_json(["losses", spec_file({"preset": "quad-suv", "front": {"drivetrain": edu}, "rear": {"layout": "none"}})])["drivetrains"][0]
    worst, n = 0.0, 0
    for i, row in enumerate(d["efficiency"]):
        for j, e in enumerate(row):
            t = d["wheel_torque_nm"][j]
            motor_rpm = d["speed_kmh"][i] / 3.6 / 0.36 * 9 * 60 / (2 * math.pi)
            if e is None or abs(t) / 9 < 100 or motor_rpm < 4000:
                continue
            worst = max(worst, abs(e - 0.9))  # motoring P / (P + P (1/0.9 - 1)); generating 1 - 0.1
            n += 1
    check(n > 100 and worst < 1e-12, "a constant 90 %% drive-unit map is the drivetrain's efficiency (%d points, worst %.1e)" % (n, worst))


# physical parameters given directly: the derived ones written back give the same car exactly; a
# surface PMSM (L_d = L_q) with no iron or mechanical loss has the copper loss 1.5 R (T / (1.5 p psi))^2
# at every torque below base speed; missing, unknown and misplaced parameters are named
def test_physical_parameters_given_directly():
    for preset, axle in (("quad-suv", "front"), ("model3-awd", "front"), ("model3-awd", "rear")):
        base = {"preset": preset, "cycle": "udds", "strategies": ["ED", "OPT"]}
        dts = run_json(["losses", spec_file(base)])["drivetrains"]
        dt = next(d for d in dts if axle in d["axles"])
        params = {k: v for k, v in dt["derived_motor_parameters"].items() if k not in ("phase_voltage_max_v", "base_speed_rpm")}
        a = run_json(["simulate", spec_file(base)])
        b = run_json(["simulate", spec_file(dict(base, **{axle: {"drivetrain": {"motor": {"losses": {"model": "physical", "parameters": params}}}}}))])
        for k in ("ED", "OPT"):
            check(a["results"][k]["battery_energy_wh"] == b["results"][k]["battery_energy_wh"],
                  "%s %s: the derived parameters given back give the same %s energy" % (preset, axle, k))
        worse = dict(params, stator_resistance_ohm=2 * params["stator_resistance_ohm"])
        c = run_json(["simulate", spec_file(dict(base, **{axle: {"drivetrain": {"motor": {"losses": {"model": "physical", "parameters": worse}}}}}))])
        check(c["results"]["ED"]["losses_wh"]["motor"] > a["results"]["ED"]["losses_wh"]["motor"],
              "%s %s: twice the stator resistance loses more in the motor" % (preset, axle))
    p, psi, r = 4, 0.06, 0.02
    spm = {"pole_pairs": p, "current_max_a": 500, "stator_resistance_ohm": r, "flux_linkage_wb": psi,
           "ld_h": 1.5e-4, "lq_h": 1.5e-4}
    dt = {"motor": {"technology": "pmsm", "peak_torque_nm": 150, "peak_power_w": 60000, "max_speed_rpm": 12000,
                    "losses": {"model": "physical", "parameters": spm}}}
    m = run_json(["losses", spec_file({"preset": "quad-suv", "front": {"drivetrain": dt}, "rear": {"layout": "none"}})])["drivetrains"][0]["motor"]
    worst, n = 0.0, 0
    for i in (1, 2, 3):
        for j, t in enumerate(m["torque_nm"]):
            if t == 0 or m["loss_w"][i][j] is None:
                continue
            want = 1.5 * r * (t / (1.5 * p * psi)) ** 2
            worst = max(worst, abs(m["loss_w"][i][j] - want) / want)
            n += 1
    check(n > 100 and worst < 1e-6, "surface PMSM: copper loss 1.5 R (T / (1.5 p psi))^2 over %d points (worst %.1e)" % (n, worst))
    def err_of(params, tech="pmsm"):
        d = json.loads(json.dumps(dt))
        d["motor"]["technology"] = tech
        d["motor"]["losses"]["parameters"] = params
        rc, _, e = run(["simulate", spec_file({"preset": "quad-suv", "front": {"drivetrain": d}, "rear": {"layout": "none"}})])
        return rc, json.loads(e)["error"] if rc else None
    rc, e = err_of({k: v for k, v in spm.items() if k != "ld_h"})
    check(rc == 2 and e["code"] == "missing" and "ld_h" in e["message"], "a missing parameter is named: %s" % e)
    rc, e = err_of(dict(spm, lq_mh=0.1))
    check(rc == 2 and e["code"] == "unknown_key" and e["path"].endswith("/parameters/lq_mh") and "flux_linkage_wb" in e["message"],
          "an unknown parameter is named with the valid ones: %s" % e)
    rc, e = err_of(dict(spm, stator_resistance_ohm=-1))
    check(rc == 2 and e["code"] == "out_of_range" and e["path"].endswith("/stator_resistance_ohm"), "a negative resistance: %s" % e)
    rc, e = err_of(spm, "srm")
    check(rc == 2 and e["code"] == "invalid_value" and "srm" in e["message"], "the SRM takes no parameters: %s" % e)


# map: the contract's shape, the key, switching torques and a single-axle car
def test_map():
    mp = run_json(["map", spec_file({"preset": "quad-suv"})])
    check(len(mp["key"]) == 64 and all(c in "0123456789abcdef" for c in mp["key"]), "map key is SHA-256 hex")
    for half in ("traction", "braking"):
        h = mp[half]
        check(len(h["r"]) == len(h["speed_kmh"]) and len(h["r"][0]) == len(h["side_torque_nm"]), half + " grid")
        check(set(h["side_loss_w"]) == {"ED", "SA", "ICA"}, half + " losses")
        worse = [1 for i in range(len(h["r"])) for j in range(len(h["r"][0]))
                 if h["r"][i][j] is not None and h["side_loss_w"]["ICA"][i][j] > min(
                     h["side_loss_w"]["ED"][i][j], h["side_loss_w"]["SA"][i][j]) * (1 + 1e-9) + 1e-9]
        check(not worse, half + ": the optimum never loses more than ED or SA at a node")
    ts = mp["tau_sw"]
    check(len(ts["side_torque_nm"]) == len(ts["speed_kmh"]) == len(ts["regime"]), "tau_sw arrays")
    check(all((t is None) == (g != "switch") for t, g in zip(ts["side_torque_nm"], ts["regime"])),
          "tau_sw is null exactly where there is no root")
    check(ts["regime"][5] == "switch", "the PMSM SUV switches (its idle discount)")
    again = run_json(["map", spec_file({"preset": "quad-suv"})])
    check(again["key"] == mp["key"], "the key is deterministic")
    other = run_json(["map", spec_file({"preset": "quad-suv", "options": {"front_ratio_min": 0.3}})])
    check(other["key"] != mp["key"], "the key changes with the inputs")
    one = run_json(["map", spec_file({"preset": "quad-suv", "front": {"layout": "none"}})])
    check(one["single_axle"] is True and "note" in one, "a single-axle car says so")


# simulate: the contract's names, --strategies, --traces, --csv
def test_simulate():
    sim = run_json(["simulate", spec_file({"preset": "model3-awd", "cycle": "udds"}), "--strategies", "ED,OPT", "--traces"])
    check(sorted(sim["results"]) == ["ED", "OPT"], "--strategies picks the strategies")
    r = sim["results"]["OPT"]
    for key in ("battery_energy_wh", "consumption_wh_per_km", "regen_energy_wh", "distance_km", "losses_wh",
                "wall_energy_wh", "energy_balance_residual", "trace_miss_s", "range_km", "traces", "drivetrains"):
        check(key in r, "simulate result has " + key)
    check(set(r["losses_wh"]) == {"motor", "inverter", "gearbox", "battery", "friction_brake", "rolling", "aero"},
          "loss breakdown keys")
    check(len(r["traces"]["time_s"]) == 1370 and len(r["traces"]["soc"]) == 1370, "a trace sample per cycle sample")
    check(abs(r["distance_km"] - 11.9904) < 1e-3, "UDDS distance")
    check(abs(r["consumption_wh_per_km"] - r["battery_energy_wh"] / r["distance_km"]) < 1e-9, "consumption")
    check(abs(r["wall_energy_wh"] - r["energy_wh"]["internal"] / 0.86) < 1e-9,
          "wall energy over the default charger (0.86)")
    check(sim["savings_pct"]["OPT"]["vs_ED"] >= -1e-9, "OPT saves against ED")
    check(sim["spec"]["strategies"] == ["ED", "OPT"] and sim["spec"]["options"]["traces"] is True, "overrides echoed")
    rc, out, _ = run(["simulate", spec_file({"preset": "quad-suv", "cycle": "sc03"}), "--csv"])
    rows = out.strip().splitlines()
    check(rc == 0 and rows[0].startswith("strategy,battery_energy_wh") and len(rows) == 6, "--csv: a row per strategy")
    rc, _, err = run(["simulate", spec_file({"preset": "quad-suv"}), "--strategies", "ED,XX"])
    check(rc == 2 and "/strategies/1" in err, "a bad --strategies names its place")


# thinned traces: the forward model at 0.01 s on a 60 s cycle has 6001 samples; every 1 s keeps
# 61 (t = 0, 1, ..., 60), each equal to the full trace's sample at the same time
def test_thinned_traces():
    fw = {"preset": "quad-suv", "cycle": {"time_s": [0, 10, 30, 40, 60], "speed_kmh": [0, 50, 50, 20, 0]},
          "strategies": ["ICA"], "options": {"model": "forward", "traces": True}}
    full = run_json(["simulate", spec_file(fw)])["results"]["ICA"]["traces"]
    thin = run_json(["simulate", spec_file(dict(fw, options=dict(fw["options"], trace_interval_s=1)))])["results"]["ICA"]["traces"]
    check(len(full["time_s"]) == 6001 and len(thin["time_s"]) == 61, "thinned traces: %d of %d samples" % (len(thin["time_s"]), len(full["time_s"])))
    at = {round(t, 6): i for i, t in enumerate(full["time_s"])}
    check([round(t, 6) for t in thin["time_s"]] == [float(k) for k in range(61)], "a sample every second, the last included")
    check(all(thin[c][j] == full[c][at[round(t, 6)]] for c in full for j, t in enumerate(thin["time_s"])),
          "each kept sample is the full trace's sample at that time, every column")
    odd = run_json(["simulate", spec_file(dict(fw, options=dict(fw["options"], trace_interval_s=7)))])["results"]["ICA"]["traces"]
    check([round(t, 6) for t in odd["time_s"]] == [0, 7, 14, 21, 28, 35, 42, 49, 56, 60], "every 7 s, then the last sample")
    rc, _, err = run(["simulate", spec_file(dict(fw, options=dict(fw["options"], trace_interval_s=0)))])
    check(rc == 2 and "/options/trace_interval_s" in err, "a zero trace interval is refused by name")

    # an answer carries at most 50,000 trace samples over its strategies: 1999 s at 0.01 s
    # (199,901 steps) for two strategies is thinned to 25,000 per strategy, interval
    # 1999 / 24,998 s; an interval that keeps more is refused, naming the smallest that fits
    long = {"preset": "quad-suv", "cycle": {"time_s": [0, 1999], "speed_kmh": [50, 50]}, "strategies": ["ED", "SA"],
            "options": {"traces": True, "dt_s": 0.01}}
    res = run_json(["simulate", spec_file(long)])["results"]
    for k in ("ED", "SA"):
        t = res[k]["traces"]["time_s"]
        check(len(t) <= 25000 and len(t) > 24000 and t[0] == 0 and abs(t[-1] - 1999) < 1e-9,
              "%s: %d samples, 0 to 1999 s" % (k, len(t)))
        check(all(b - a >= 1999 / 24998 * (1 - 1e-6) for a, b in zip(t[:-2], t[1:-1])), "evenly thinned")
    rc, _, err = run(["simulate", spec_file(dict(long, options=dict(long["options"], trace_interval_s=0.05)))])
    check(rc == 2 and "/options/trace_interval_s" in err and "at least 0.08 s" in err,
          "an interval keeping 2 x 39,982 samples is refused: %s" % err[:200])

    # a trace is thinned as it is written, so a traced run is not held to fewer steps than an
    # untraced one: 2100 s of the forward model at 0.01 s (210,001 steps) is thinned to an
    # interval of 2100 / 49,998 = 0.042 s, which on the 0.01 s steps keeps every fifth sample:
    # 42,001 of them, 0 s to 2100 s; tracing changes no result
    fw_long = {"preset": "quad-suv", "cycle": {"time_s": [0, 2100], "speed_kmh": [50, 50]}, "strategies": ["ED"],
               "options": {"model": "forward", "dt_s": 0.01}}
    plain = run_json(["simulate", spec_file(fw_long)])["results"]["ED"]
    traced = run_json(["simulate", spec_file(dict(fw_long, options=dict(fw_long["options"], traces=True)))])["results"]["ED"]
    t = traced["traces"]["time_s"]
    check(len(t) == 42001 and t[0] == 0 and abs(t[-1] - 2100) < 1e-9, "210,001 traced steps: %d samples" % len(t))
    check(all(abs(b - a - 0.05) < 1e-9 for a, b in zip(t, t[1:])), "every fifth step's sample")
    check(traced["energy_wh"] == plain["energy_wh"], "a traced run's energies are the untraced run's")

    yaw = {"time_s": [0, 10, 20, 30], "speed_kmh": [0, 40, 40, 0], "yaw_moment_nm": [0, 500, -500, 0]}
    tv = run_json(["simulate", spec_file({"preset": "quad-suv", "cycle": yaw, "strategies": ["ED"]})])
    check(tv["spec"]["cycle"]["yaw_moment_nm"] == [0, 500, -500, 0], "yaw moment echoed")
    rc, _, err = run(["simulate", spec_file({"preset": "model3-awd", "cycle": yaw, "strategies": ["ED"]})])
    check(rc == 2 and "/cycle/yaw_moment_nm" in err, "no torque vectoring through a differential")


# batch: 200 specs, 5 of them bad, in 2 threads: 195 results and 5 errors in input order,
# identical to one thread and to running them one by one
def test_batch():
    d2 = tempfile.mkdtemp()
    jl = os.path.join(d2, "in.jsonl")
    short = {"time_s": [0, 10, 30, 40, 60], "speed_kmh": [0, 50, 50, 20, 0]}
    bad_at = {7, 33, 101, 150, 199}
    specs = []
    for i in range(200):
        poly = {"motor": {"losses": {"model": "polynomial", "terms": [[0, 0, 100], [1, 0, 0.1], [0, 2, 0.02]]}}}
        sp = {"preset": "quad-suv", "cycle": dict(short, name="c%d" % i), "strategies": ["ED", "SA"],
              "vehicle": {"mass_kg": 2000 + 2 * i}, "front": {"drivetrain": poly}, "rear": {"drivetrain": poly}}
        if i in bad_at:
            sp["vehicle"]["mass_kg"] = -i
        specs.append(sp)
    with open(jl, "w") as f:
        for sp in specs:
            f.write(json.dumps(sp) + "\n")
    outs = {}
    for jobs in ("2", "1"):
        o = os.path.join(d2, "out%s.jsonl" % jobs)
        rb = subprocess.run([EVT, "batch", jl, "--jobs", jobs, "--out", o], capture_output=True, text=True, timeout=300)
        check(rb.returncode == 2, "batch with bad specs exits 2 (jobs %s)" % jobs)
        check("200 specs, 195 ok, 5 failed" in rb.stderr, "batch summary line: " + rb.stderr.strip()[-80:])
        outs[jobs] = [json.loads(l) for l in open(o) if l.strip()]
    lines = outs["2"]
    check(len(lines) == 200 and [l["index"] for l in lines] == list(range(200)), "200 lines in input order")
    check([i for i, l in enumerate(lines) if "error" in l] == sorted(bad_at), "errors where the bad specs were")
    check(lines == outs["1"], "2 threads give the same lines as 1")
    for i in (0, 58, 199 - 1):
        one = run_json(["simulate", spec_file(specs[i])])
        check(one["results"] == lines[i]["results"], "batch line %d equals its own simulate" % i)
    o = os.path.join(d2, "shard.csv")
    rb = subprocess.run([EVT, "batch", jl, "--shard", "1/4", "--out", o], capture_output=True, text=True, timeout=300)
    rows = open(o).read().strip().splitlines()
    check(rows[0].startswith("index,source,name,strategy"), "batch CSV header names the spec")
    n_bad = len([i for i in bad_at if i % 4 == 1])
    check(len(rows) == 1 + 2 * (50 - n_bad) + n_bad, "shard 1/4: 50 specs, %d of them bad" % n_bad)
    table = list(csv.DictReader(rows))
    # the index is the spec's place in the whole input: shard 1/4 holds 1, 5, 9, ...
    check(sorted({int(r["index"]) for r in table}) == list(range(1, 200, 4)), "shard keeps global indices")
    check(all(r["source"] == "line %d" % (int(r["index"]) + 1) for r in table), "source is the input line")
    named = {int(r["index"]): r["name"] for r in table if r["strategy"] != "error"}
    check(named[1] == "quad-suv", "the spec's name (the preset's) in the CSV: %r" % named[1])
    # shards merged by index give the unsharded output
    merged = []
    for k in range(3):
        rk = subprocess.run([EVT, "batch", jl, "--shard", "%d/3" % k], capture_output=True, text=True, timeout=300)
        merged += [json.loads(l) for l in rk.stdout.splitlines() if l.strip()]
    merged.sort(key=lambda l: l["index"])
    check(merged == lines, "3 shards merged by index equal the whole batch")
    for bad in ("/3", "1/", "3/3", "-1/3", "+1/3", " 1/3", "1/3x", "1/18446744073709551616", "1/0", "a/b"):
        rb = subprocess.run([EVT, "batch", jl, "--shard", bad], capture_output=True, text=True, timeout=60)
        check(rb.returncode == 2 and "--shard" in rb.stderr and not rb.stdout, "--shard %r refused" % bad)
    before = open(jl).read()
    rb = subprocess.run([EVT, "batch", jl, "--out", jl], capture_output=True, text=True, timeout=60)
    check(rb.returncode == 2 and "input" in rb.stderr and open(jl).read() == before,
          "--out naming the input is refused and the input kept")
    d3 = tempfile.mkdtemp()
    with open(os.path.join(d3, "a.json"), "w") as f:
        json.dump(specs[0], f)
    rb = subprocess.run([EVT, "batch", d3, "--out", os.path.join(d3, "a.json")], capture_output=True, text=True, timeout=60)
    check(rb.returncode == 2 and json.load(open(os.path.join(d3, "a.json"))) == specs[0],
          "--out naming a file of the input directory is refused")


def batch_lines(path, jobs, d):
    """The answers of `evtorque batch PATH --jobs JOBS`, written in folder d, without the lines'
    index and source."""
    o = os.path.join(d, "out.jsonl")
    subprocess.run([EVT, "batch", path, "--jobs", jobs, "--out", o], capture_output=True, text=True, timeout=300)
    out = [json.loads(l) for l in open(o) if l.strip()]
    for l in out:
        l.pop("index"), l.pop("source")
    return out


# a batch steps consecutive specs of one cycle together (api_simulate_each); every line is what
# the spec gives alone, whatever its neighbours: other masses, two strategies, a bad spec, traces,
# the forward model, another cycle, a spec's own cycle with the same samples, --jobs 1 and 2
def test_batch_lines_equal_each_spec_alone():
    d = tempfile.mkdtemp()
    base = {"preset": "quad-suv", "cycle": "us06", "strategies": ["ED"]}
    specs = []
    for i in range(11):
        sp = json.loads(json.dumps(base))
        sp["vehicle"] = {"mass_kg": 2000 + 37 * i}
        if i == 2:
            sp["strategies"] = ["ED", "SA", "ICA"]
        if i == 4:
            sp["vehicle"]["mass_kg"] = -5  # refused: its neighbours still run together
        if i == 5:
            sp["options"] = {"traces": True}
        if i == 6:
            sp["options"] = {"model": "forward"}
        if i == 8:
            sp["cycle"] = "udds"
        if i == 9:
            sp["cycle"] = {"name": "mine", "time_s": [0, 10, 30, 40, 60], "speed_kmh": [0, 50, 50, 20, 0]}
        if i == 10:
            sp["cycle"] = {"name": "mine too", "time_s": [0, 10, 30, 40, 60], "speed_kmh": [0, 50, 50, 20, 0]}
        specs.append(sp)
    jl = os.path.join(d, "in.jsonl")
    with open(jl, "w") as f:
        for sp in specs:
            f.write(json.dumps(sp) + "\n")

    def lines(path, jobs):
        return batch_lines(path, jobs, d)

    alone = []
    for i, sp in enumerate(specs):
        one = os.path.join(d, "one%d.jsonl" % i)
        with open(one, "w") as f:
            f.write(json.dumps(sp) + "\n")
        alone += lines(one, "1")
    check(["error" in l for l in alone] == [i == 4 for i in range(11)], "only the bad spec fails alone")
    check(alone[9]["cycle"]["name"] == "mine" and alone[10]["cycle"]["name"] == "mine too", "each its own cycle")
    for jobs in ("1", "2"):
        got = lines(jl, jobs)
        same = [i for i in range(11) if got[i] == alone[i]]
        check(same == list(range(11)), "--jobs %s: every line is the spec's alone (equal: %s)" % (jobs, same))


# size: the design meets every requirement when checked again, the binding one with equality;
# the mass fixed point does not depend on where it starts; an impossible requirement is named
def test_size():
    req = {"top_speed_kmh": 180, "accel_0_100_s": 6.5, "gradeability": [{"grade_pct": 12, "speed_kmh": 60}],
           "start_grade_pct": 30, "range_km": 400, "range_cycle": "wltc_class3b"}
    sz = run_json(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": req})])
    check(sz["converged"] and "accel_0_100_s" in sz["binding"], "sizing converged, 0-100 binding")
    pf = run_json(["perf", spec_file(dict(sz["design"], options=dict(sz["design"]["options"], gradeability_speeds_kmh=[60])))])
    check(pf["top_speed_kmh"] >= 0.99 * 180 and pf["start_grade_pct"] >= 0.99 * 30, "perf meets top speed and start grade")
    check(abs(pf["accel_0_100_s"] - 6.5) <= 0.01 * 6.5 and abs(pf["accel_0_100_s"] - 6.5) < 1e-3, "the binding 0-100 time is met with equality")
    check(pf["gradeability"][0]["grade_pct"] >= 0.99 * 12, "gradeability met")
    sm = run_json(["simulate", spec_file(dict(sz["design"], strategies=["ICA"]))])
    check(sm["results"]["ICA"]["range_km"] >= 0.99 * 400, "simulate meets the range")
    check(abs(sm["results"]["ICA"]["range_km"] - sz["requirements"]["range_km"]["achieved"]) < 1e-6, "reported range is simulate's")
    lo, hi = sz["drivetrains"]["front"]["ratio_window"]
    check(lo <= sz["drivetrains"]["front"]["ratio"] <= hi, "the chosen ratio lies in its window")
    sz2 = run_json(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": req,
                                       "constraints": {"start_mass_kg": 3500}})])
    check(abs(sz2["vehicle_mass_kg"] - sz["vehicle_mass_kg"]) < 0.5 and
          sz2["design"]["battery"]["cells_parallel"] == sz["design"]["battery"]["cells_parallel"] and
          abs(sz2["power_scale"] - sz["power_scale"]) < 1e-3 * sz["power_scale"],
          "the fixed point is independent of the start mass (%.2f vs %.2f kg)" % (sz2["vehicle_mass_kg"], sz["vehicle_mass_kg"]))
    rc, out, err = run(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": dict(req, accel_0_100_s=0.5)})])
    e = json.loads(err)["error"] if rc == 2 else {}
    check(e.get("code") == "infeasible" and e.get("path") == "/requirements/accel_0_100_s", "0.5 s to 100 km/h is infeasible, by name")
    rc, _, err = run(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": {"top_speed_kmh": -1}})])
    check(rc == 2 and "/requirements/top_speed_kmh" in err, "a bad requirement names its path")


# size --sweep: every combination, sized and simulated; the Pareto front is the non-dominated set
def test_sweep():
    sw = {"base": {"preset": "quad-suv"}, "requirements": {"accel_0_100_s": 8},
          "sweep": {"ratios": [9, 10.5], "technologies": ["pmsm", "im"], "front_power_shares": [0.5], "cycles": ["udds"]}}
    rs = run_json(["size", spec_file(sw), "--sweep", "--jobs", "2"])
    pts = rs["points"]
    check(len(pts) == 4 and all(p["feasible"] for p in pts), "4 sweep points, all feasible")
    check(sorted((p["ratio"], p["technology"]) for p in pts) == [(9, "im"), (9, "pmsm"), (10.5, "im"), (10.5, "pmsm")], "sweep grid")
    def opt(p):
        return p["cycles"]["udds"]["battery_energy_wh"]["OPT"]
    front = set(rs["pareto"])
    for i, a in enumerate(pts):
        dom = any(j != i and b["installed_power_w"] <= a["installed_power_w"] and opt(b) <= opt(a) and
                  (b["installed_power_w"] < a["installed_power_w"] or opt(b) < opt(a)) for j, b in enumerate(pts))
        check((i in front) == (not dom), "Pareto membership of point %d" % i)
    im = [p for p in pts if p["technology"] == "im"][0]
    pm = [p for p in pts if p["technology"] == "pmsm"][0]
    check(im["cycles"]["udds"]["savings_pct"]["CA"]["vs_ED"] > pm["cycles"]["udds"]["savings_pct"]["CA"]["vs_ED"],
          "induction machines gain more from CA than PMSMs (idle losses)")
    rc, _, err = run(["size", spec_file(dict(sw, sweep={"technologies": ["dc"]})), "--sweep"])
    check(rc == 2 and "/sweep/technologies/0" in err, "a bad sweep names its path")
    # a share that leaves an axle (almost) no power is refused by name, never a NaN downstream;
    # the same request once leaked every point's error object (LeakSanitizer in the ASan build)
    for share in (1e-300, 0, 1):
        rc, _, err = run(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": {},
                                             "sweep": {"ratios": list(range(5, 37)), "front_power_shares": [0.5, share],
                                                       "technologies": ["pmsm", "im", "srm"], "cycles": ["sc03"]}}), "--sweep"])
        check(rc == 2 and "/sweep/front_power_shares/1" in err and "nan" not in err.lower(),
              "front power share %g refused: %s" % (share, err.strip()))
    bad = run_json(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": {"accel_0_100_s": 0.5},
                                       "sweep": {"ratios": [9], "technologies": ["pmsm", "srm"], "cycles": ["sc03"]}}),
                    "--sweep"])
    check(len(bad["points"]) == 2 and all(not p["feasible"] and p["error"]["code"] == "infeasible" and
                                          p["error"]["path"] == "/requirements/accel_0_100_s" for p in bad["points"]),
          "infeasible sweep points carry their error")


# errors: exit 2, one JSON object on stderr naming the path
def test_errors():
    rc, out, err = run(["perf", spec_file({"preset": "quad-suv", "vehicle": {"mass_kg": -5}})])
    check(rc == 2 and out == "", "bad spec exit 2, nothing on stdout")
    e = json.loads(err)["error"]
    check(e["path"] == "/vehicle/mass_kg" and e["code"] and "-5" in e["message"], "error object")
    rc, _, err = run(["perf", os.path.join(TMP, "missing.json")])
    check(rc == 2 and "cannot open" in err, "missing file")
    rc, _, err = run(["perf", "-"], stdin="{oops")
    check(rc == 2 and "line 1" in err, "malformed JSON")
    rc, _, _ = run(["frobnicate"])
    check(rc == 2, "unknown command exit 2")
    rc, _, _ = run([])
    check(rc == 2, "no command exit 2")
    for cmd in ("simulate", "size", "batch", "perf", "losses", "map", "cycles", "presets", "schema"):
        rc, out, _ = run([cmd, "--help"])
        check(rc == 0 and "usage: evtorque " + cmd in out, "%s --help" % cmd)
    rc, out, _ = run(["--help"])
    check(rc == 0 and "evtorque perf" in out, "--help")


# the committed schema is the one the decoder's tables produce
def test_schema_is_current():
    schema = run_json(["schema"])
    with open(os.path.join(ROOT, "schema", "spec.json")) as f:
        check(json.load(f) == schema, "schema/spec.json is up to date (evtorque schema > schema/spec.json)")
    ref = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "schema_doc.py"),
                          os.path.join(ROOT, "schema", "spec.json")], capture_output=True, text=True)
    with open(os.path.join(ROOT, "docs", "spec-reference.md")) as f:
        check(ref.returncode == 0 and f.read() == ref.stdout, "docs/spec-reference.md is up to date (make schema)")
    mass = schema["properties"]["vehicle"]["properties"]["mass_kg"]
    check(mass["minimum"] == 50 and mass["maximum"] == 100000, "schema bounds (the core's, veh.c)")
    check(schema["properties"]["vehicle"]["properties"]["drag_coefficient"]["exclusiveMinimum"] == 0, "open bound")


# results against the schemas in schema/ (DESIGN.md: every request and response)
def test_results_conform_to_schemas():
    for name, out in (("simulate-result", run_json(["simulate", spec_file({"preset": "quad-suv", "cycle": "hwfet"})])),
                      ("map-result", run_json(["map", spec_file({"preset": "model3-awd"})])),
                      ("losses-result", run_json(["losses", spec_file({"preset": "model3-awd"})])),
                      ("performance-result", run_json(["perf", spec_file({"preset": "model3-awd"})])),
                      ("sizing-result", run_json(["size", spec_file({"base": {"preset": "quad-suv"}, "requirements": {"range_km": 300}})])),
                      ("cycles-result", run_json(["cycles"])), ("cycle-result", run_json(["cycles", "nedc"])),
                      ("presets-result", run_json(["presets"]))):
        with open(os.path.join(SCHEMAS, name + ".json")) as f:
            errs = conforms(out, json.load(f))
        check(not errs, "%s conforms to schema/%s.json: %s" % (name, name, errs[:3]))
    rc, _, err = run(["perf", "/nonexistent.json"])
    with open(os.path.join(SCHEMAS, "error.json")) as f:
        err_schema = json.load(f)
    check(not conforms(json.loads(err), err_schema), "errors conform to schema/error.json")
    check(err_schema == run_json(["schema", "error"]), "schema/error.json is up to date (make schema)")
    ref = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "error_doc.py"),
                          os.path.join(SCHEMAS, "error.json")], capture_output=True, text=True)
    with open(os.path.join(ROOT, "docs", "errors.md")) as f:
        check(ref.returncode == 0 and f.read() == ref.stdout, "docs/errors.md is up to date (make schema)")
    # every code the error table knows is in the schema's enum, each at most once, and the errors
    # seen in this test use only those codes
    codes = err_schema["properties"]["error"]["properties"]["code"]["enum"]
    check(len(codes) == len(set(codes)) and {"bad_json", "wrong_type", "out_of_range", "not_found", "busy",
                                             "timeout", "out_of_memory", "infeasible"} <= set(codes),
          "the error schema lists the table's codes: %s" % codes)
    for args, spec in ((["perf"], {"preset": "quad-suv", "vehicle": {"mass_kg": -5}}),
                       (["perf"], {"preset": "nope"}), (["simulate"], {"preset": "quad-suv", "cycle": "nope"}),
                       (["size"], {"base": {"preset": "quad-suv"}, "requirements": {"accel_0_100_s": 0.5}})):
        rc, _, err = run(args + [spec_file(spec)])
        check(rc == 2 and json.loads(err)["error"]["code"] in codes, "code of %s is documented: %s" % (spec, err))


# the README's worked example prints what the README shows
# groups hold at most 16 strategy runs in all (SIM_STRATEGIES_MAX): specs of four strategies go
# four at a time; a spec that cannot be stepped with the others (traces) runs alone while the rest
# of its group still runs together; every line is what the spec gives alone
def test_batch_groups_by_their_strategy_runs():
    d = tempfile.mkdtemp()
    specs = []
    for i in range(7):
        sp = {"preset": "quad-suv", "cycle": "us06", "strategies": ["ED", "SA", "CA", "ICA"],
              "vehicle": {"mass_kg": 2100 + 41 * i}}
        if i == 2:
            sp["options"] = {"traces": True}
        specs.append(sp)
    jl = os.path.join(d, "in.jsonl")
    with open(jl, "w") as f:
        for sp in specs:
            f.write(json.dumps(sp) + "\n")

    def lines(path):
        return batch_lines(path, "1", d)

    alone = []
    for i, sp in enumerate(specs):
        one = os.path.join(d, "one%d.jsonl" % i)
        with open(one, "w") as f:
            f.write(json.dumps(sp) + "\n")
        alone += lines(one)
    got = lines(jl)
    check(len(got) == 7 and all("results" in l for l in got), "seven answers")
    check([sorted(l["results"]) for l in got] == [sorted(["ED", "SA", "CA", "ICA"])] * 7, "four strategies each")
    same = [i for i in range(7) if got[i] == alone[i]]
    check(same == list(range(7)), "every line is the spec's alone (equal: %s)" % same)
    wh = [l["results"]["ED"]["battery_energy_wh"] for l in got]
    check(all(a < b for a, b in zip(wh, wh[1:])), "a heavier car uses more: %s" % wh)


def test_readme_example():
    with open(os.path.join(ROOT, "README.md")) as f:
        readme = f.read()
    marker = "$ build/evtorque perf examples/model3-awd.json | python3 -m json.tool | head -n 37\n"
    check(marker in readme, "README has the worked example")
    if marker in readme:
        shown = readme.split(marker, 1)[1].split("```", 1)[0]
        rc, out, _ = run(["perf", os.path.join(ROOT, "examples", "model3-awd.json")])
        pretty = json.dumps(json.loads(out), indent=4).splitlines()[:37]
        lines = shown.splitlines()
        same = len(lines) == len(pretty)
        for a, b in zip(lines, pretty):  # the same text, numbers within 1e-9 relative
            ka, _, va = a.rpartition(": ")
            kb, _, vb = b.rpartition(": ")
            try:
                x, y = float(va.rstrip(",")), float(vb.rstrip(","))
                same = same and ka == kb and abs(x - y) <= 1e-9 * max(abs(y), 1e-300)
            except ValueError:
                same = same and a == b
        check(same, "README example output is current")



# powertrain: a car from the Test Car List's fields alone, expanded by the rules of docs/spec.md
def test_powertrain_shorthand_expands_by_its_rules():
    w_max = 16000 * 2 * math.pi / 60
    car = {"vehicle": {"mass_kg": 1500, "road_load": {"a_n": 150, "b_n_per_mps": 1.0, "c_n_per_mps2": 0.35}},
           "powertrain": {"drive": "awd", "motors": 2, "rated_power_kw": 300}, "cycle": "udds",
           "strategies": ["ED", "OPT"]}
    sim = run_json(["simulate", spec_file(car)])
    sp = sim["spec"]
    f, r = sp["front"], sp["rear"]
    check(f["layout"] == "axle" and r["layout"] == "axle", "awd 2: one drivetrain per axle")
    fm, rm = f["drivetrain"]["motor"], r["drivetrain"]["motor"]
    check(fm["technology"] == "im" and rm["technology"] == "pmsm", "IM front, PMSM rear")
    check(abs(fm["peak_power_w"] - 120e3) < 1e-6 and abs(rm["peak_power_w"] - 180e3) < 1e-6, "40/60 split")
    check(abs(rm["peak_torque_nm"] - 180e3 / (w_max / 3)) < 1e-9, "base speed a third of 16 000 rpm")
    v = sp["vehicle"]
    check(abs(v["wheel_radius_m"] - 0.31) < 1e-12 and abs(v["wheelbase_m"] - 2.70) < 1e-12 and
          abs(v["cg_to_front_m"] - 1.35) < 1e-12, "geometry from 1500 kg")
    check(abs(r["drivetrain"]["gearbox"]["ratio"] - w_max * 0.31 / (200 / 3.6)) < 1e-9, "ratio for 200 km/h")
    check("powertrain" not in sp, "the echo is the expansion")
    again = run_json(["simulate", spec_file(sp)])
    check(again["results"]["OPT"]["battery_energy_wh"] == sim["results"]["OPT"]["battery_energy_wh"],
          "the echo simulates the same car")
    one = run_json(["simulate", spec_file(dict(car, powertrain={"drive": "front", "motors": 1, "rated_power_kw": 100}))])
    check(one["spec"]["front"]["layout"] == "axle" and one["spec"]["rear"]["layout"] == "none", "front, 1 motor")
    quad = run_json(["simulate", spec_file(dict(car, powertrain={"drive": "awd", "motors": 4, "rated_power_kw": 400}))])
    check(quad["spec"]["front"]["layout"] == "independent" and
          abs(quad["spec"]["rear"]["drivetrain"]["motor"]["peak_power_w"] - 100e3) < 1e-6, "awd 4: 100 kW each")
    for bad, path in ((dict(car, front={"layout": "none"}), "/powertrain"),
                      (dict(car, powertrain={"drive": "awd", "motors": 1, "rated_power_kw": 100}), "/powertrain/motors"),
                      (dict(car, powertrain={"drive": "front", "motors": 3, "rated_power_kw": 100}), "/powertrain/motors"),
                      (dict(car, powertrain={"drive": "up", "motors": 1, "rated_power_kw": 100}), "/powertrain/drive"),
                      (dict(car, powertrain={"drive": "rear", "motors": 1}), "/powertrain/rated_power_kw")):
        rc, _, err = run(["simulate", spec_file(bad)])
        check(rc == 2 and json.loads(err)["error"]["path"] == path, "bad powertrain names %s: %s" % (path, err))


# road load: coast-down and physical coefficients together are refused; the driveline drag the
# coast-down holds is counted once (a separate ledger term), rolling and aero stay as measured
def test_coast_down_road_load_counts_the_driveline_drag_once():
    rc, _, err = run(["perf", spec_file({"preset": "quad-suv", "vehicle": {
        "road_load": {"a_n": 150, "b_n_per_mps": 1, "c_n_per_mps2": 0.4}}})])
    e = json.loads(err)["error"]
    check(rc == 2 and e["code"] == "conflict" and e["path"] == "/vehicle/drag_coefficient", "both road loads: %s" % e)
    base = {"preset": "model3-awd", "cycle": "udds", "strategies": ["ED", "OPT"]}
    on = run_json(["simulate", spec_file(base)])["results"]
    off = run_json(["simulate", spec_file(dict(base, vehicle={"road_load": {
        "a_n": 156, "b_n_per_mps": 0.86, "c_n_per_mps2": 0.329, "includes_driveline_drag": False}}))])["results"]
    for s in ("ED", "OPT"):
        moved = on[s]["energy_wh"]["driveline_drag_moved"]
        check(off[s]["energy_wh"]["driveline_drag_moved"] == 0 and moved > 0, "%s: drag moved only when asked" % s)
        check(on[s]["losses_wh"]["rolling"] == off[s]["losses_wh"]["rolling"] and
              on[s]["losses_wh"]["aero"] == off[s]["losses_wh"]["aero"],
              "%s: rolling and aero stay the coast-down's road load as measured" % s)
        check(on[s]["battery_energy_wh"] < off[s]["battery_energy_wh"], "%s: counted once, less energy" % s)
        check(abs(on[s]["energy_balance_residual"]) < 1e-9, "%s: the ledger still closes" % s)


# escaped NULs and invalid UTF-8 in keys and strings are refused with the path, never applied
# or echoed (the answer stays valid JSON); an escaped backslash before "u0000" is just text
def test_escaped_nul_and_bad_utf8_are_refused_with_the_path():
    cases = ((b'{"preset": "quad-suv", "vehicle": {"mass_kg\\u0000evil": 3000}}', "/vehicle"),
             (b'{"preset": "quad-suv", "strategies": ["ED\\u0000x"]}', "/strategies/0"),
             (b'{"preset": "quad-suv", "cycle": "sc03\\u0000../../etc/passwd"}', "/cycle"),
             (b'{"preset": "quad-suv", "name": "ab\xff\xfe"}', "/name"),
             (b'{"preset": "quad-suv", "na\xc3me": 1}', ""),
             (b'{"preset": "quad-suv", "name": "\xed\xa0\x80"}', "/name"))  # a UTF-16 surrogate
    for body, path in cases:
        r = subprocess.run([EVT, "perf", "-"], input=body, capture_output=True, timeout=60)
        err = r.stderr.decode("utf-8")  # valid UTF-8 whatever came in
        check(r.returncode == 2 and json.loads(err)["error"]["path"] == path, "%r refused at %s: %s" % (body, path, err))
    ok = subprocess.run([EVT, "perf", "-"], input='{"preset": "quad-suv", "name": "caf\u00e9 \\\\u0000"}'.encode(),
                        capture_output=True, timeout=60)
    check(ok.returncode == 0 and json.loads(ok.stdout)["spec"]["name"] == "caf\u00e9 \\u0000",
          "UTF-8 text and an escaped backslash pass")


# a failed write is a failure: the CLI says so and exits 1, never 0 with the results lost
def test_a_full_output_fails_loudly():
    if not os.path.exists("/dev/full"):
        return
    jl = os.path.join(TMP, "two.jsonl")
    with open(jl, "w") as f:
        f.write('{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}\n' * 2)
    with open("/dev/full", "w") as full:
        r = subprocess.run([EVT, "batch", jl], stdout=full, stderr=subprocess.PIPE, text=True, timeout=120)
        check(r.returncode == 1 and '"io"' in r.stderr, "batch to a full disk exits 1: %s" % r.stderr[-200:])
    with open(os.path.join(TMP, "one.json"), "w") as f:
        f.write('{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}')
    with open("/dev/full", "w") as full:
        r = subprocess.run([EVT, "simulate", os.path.join(TMP, "one.json")], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=120)
        check(r.returncode == 1, "simulate to a full disk exits 1")


# a JSONL input read whole, its lines not copied (not NUL-terminated): the last line without
# a newline, blank lines of spaces, tabs and CRs skipped however they end (one ending exactly at
# the end of a 4096-byte page, with nothing after it), a CRLF file, and the same specs from a pipe
def test_batch_input_lines_however_they_end():
    spec = json.dumps({"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]})
    want = batch_lines(spec_file(json.loads(spec)), "1", TMP)
    check(len(want) == 1 and "results" in want[0], "the spec alone")
    bodies = {"no final newline": spec + "\n" + spec,
              "blank lines": "  \t\n" + spec + "\n\r\n" + spec + "\n \t ",
              "CRLF": spec + "\r\n" + spec + "\r\n"}
    blank_tail = spec + "\n" + spec + "\n"
    bodies["blank to the page's end"] = blank_tail + " " * (4096 - len(blank_tail) % 4096)
    for what, body in bodies.items():
        path = os.path.join(TMP, "edge.jsonl")
        with open(path, "w") as f:
            f.write(body)
        if what == "blank to the page's end":
            check(os.path.getsize(path) % 4096 == 0, "the file ends on a page boundary")
        got = batch_lines(path, "1", TMP)
        check(got == want * 2, "%s: two answers, each the spec's alone" % what)
    r = subprocess.run([EVT, "batch", "/dev/stdin"], input=(spec + "\n" + spec).encode(), capture_output=True, timeout=120)
    got = [json.loads(l) for l in r.stdout.decode().splitlines() if l.strip()]
    for l in got:
        l.pop("index"), l.pop("source")
    check(r.returncode == 0 and got == want * 2, "the same from standard input")


# a group of specs that each bring new models runs in parts (a few models built at a time): every
# line is still the spec's alone, in input order, the cached ones among them too
def test_batch_of_new_models_equals_each_spec_alone():
    d = tempfile.mkdtemp()
    specs = []
    for i in range(9):
        poly = {"motor": {"losses": {"model": "polynomial", "terms": [[0, 0, 100 + 10 * (i % 6)], [1, 0, 0.1], [0, 2, 0.02]]}}}
        specs.append({"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED", "SA"],
                      "vehicle": {"mass_kg": 2000 + 7 * i}, "front": {"drivetrain": poly}})
    jl = os.path.join(d, "in.jsonl")
    with open(jl, "w") as f:
        for sp in specs:
            f.write(json.dumps(sp) + "\n")
    alone = []
    for i, sp in enumerate(specs):
        one = os.path.join(d, "one%d.jsonl" % i)
        with open(one, "w") as f:
            f.write(json.dumps(sp) + "\n")
        alone += batch_lines(one, "1", d)
    for jobs in ("1", "2"):
        got = batch_lines(jl, jobs, d)
        same = [i for i in range(9) if i < len(got) and got[i] == alone[i]]
        check(same == list(range(9)), "--jobs %s: every line is the spec's alone (equal: %s)" % (jobs, same))
    keys = [l["maps"]["key"] for l in alone]
    check(len(set(keys)) == 6 and keys[6:] == keys[:3], "six motors, the last three again: %s" % keys)
