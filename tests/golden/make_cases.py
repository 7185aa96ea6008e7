"""Writes tests/golden/cases.jsonl: the thesis and Model 3 presets on every built-in cycle, the
other vehicle presets on four, with all five strategies, the quad-suv with each motor
technology's drivetrain preset, a user cycle with grade and yaw, and the forward model on UDDS
and, held to its traction limit, on US06. Run from the project root:
python3 tests/golden/make_cases.py"""
import json

CYCLES = ["wltc_class3b", "wltc_class3a", "wltc_class2", "wltc_class1", "nedc", "udds", "ftp75",
          "hwfet", "us06", "sc03", "artemis_urban", "artemis_rural", "artemis_motorway_130"]
cases = []
for preset in ["quad-suv", "model3-awd"]:
    for c in CYCLES:
        cases.append({"name": "%s/%s" % (preset, c), "preset": preset, "cycle": c})
for preset in ["ioniq5-awd", "quad-suv-disconnect"]:
    for c in ["wltc_class3b", "udds", "hwfet", "us06"]:
        cases.append({"name": "%s/%s" % (preset, c), "preset": preset, "cycle": c})
for dt in ["im-80kw", "srm-80kw", "model3-front", "model3-rear"]:
    for c in ["wltc_class3b", "us06"]:
        cases.append({"name": "quad-suv+%s/%s" % (dt, c), "preset": "quad-suv", "cycle": c,
                      "front": {"drivetrain": {"preset": dt}}})
cases.append({"name": "model3-awd/hill-yaw", "preset": "quad-suv",
              "cycle": {"time_s": [0, 20, 60, 100, 120], "speed_kmh": [0, 60, 80, 40, 0],
                        "grade_pct": [0, 4, 6, -5, 0]},
              "options": {"front_ratio_min": 0.3, "regen_full_kmh": 20}})
cases.append({"name": "quad-suv/forward", "preset": "quad-suv", "cycle": "udds",
              "strategies": ["ED", "CA", "ICA"], "options": {"model": "forward"}})
# the forward model held to the drivetrains' traction limit (45 s of US06 missed at 6 t more)
cases.append({"name": "quad-suv+6t/us06-forward", "preset": "quad-suv", "cycle": "us06",
              "strategies": ["ED", "SA", "ICA"], "vehicle": {"payload_kg": 6000},
              "options": {"model": "forward"}})
with open("tests/golden/cases.jsonl", "w") as f:
    for c in cases:
        f.write(json.dumps(c) + "\n")
print(len(cases), "cases")
