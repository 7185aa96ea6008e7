#!/usr/bin/env python3
"""The daemon under hostile clients and faults, on 127.0.0.1 and ports picked here:
slowloris, many idle connections, pipelined requests, extreme numbers, NUL bytes, 1 MB
strings, a 10,000-point cycle with NaN, oversized tables; kill -9 during map writes and during
a job (the database stays intact, nothing half-written is served, the job finishes after a
restart); a request past the time budget (504, running or queued); a full and a read-only database disk (small tmpfs mounts, when run as root): the
daemon keeps computing without caching and says so in health and metrics.
Run by pytest (ctest): EVTORQUED and EVTORQUE_ROOT in the environment."""
import http.client, json, os, re, shutil, signal, socket, sqlite3, subprocess, sys, tempfile, threading, time

from harness import SLOWDOWN, DaemonProcess, check, free_port, recv_all

EVD, ROOT = os.environ["EVTORQUED"], os.environ["EVTORQUE_ROOT"]
tmp = tempfile.mkdtemp()


class Daemon(DaemonProcess):
    def __init__(self, db, workers=2, extra=()):
        super().__init__(EVD, ["--db", db, "--workers", str(workers)] + list(extra), os.path.join(tmp, "log%d"))

    def req(self, method, path, body=None, timeout=60):
        has_body = body is not None and body != b""
        st, _, raw = self.raw(method, path, body, "application/json" if has_body else None,
                              timeout=timeout)
        try:
            return st, json.loads(raw)
        except ValueError:
            return st, raw

    def kill(self, sig=signal.SIGKILL):
        self.p.send_signal(sig)
        return self.p.wait(timeout=60)


def healthy(d):
    st, h = d.req("GET", "/api/v1/health", timeout=5 * SLOWDOWN)
    return st == 200


def error_names(st, body, codes, path_part):
    return st in codes and isinstance(body, dict) and "error" in body and \
        path_part in (body["error"].get("path", "") + body["error"].get("message", ""))


def maps_of(m):
    return [m.get(k) for k in ("traction", "braking", "single_axle", "tau_sw")]


def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


DB = os.path.join(tmp, "cache.db")
specs = [{"preset": "quad-suv", "vehicle": {"mass_kg": 2000 + 10 * i}} for i in range(8)]
# long enough (OPT at 0.1 s: about 50 ms a spec, the runner taking two at a time) that a poll
# every 50 ms finds the job running
job_specs = [{"preset": "quad-suv", "cycle": "wltc_class3b", "strategies": ["ED", "OPT"],
              "options": {"dt_s": 0.1}}] * 12


def teardown_module():
    if d.p.poll() is None:  # the hostile-clients daemon, if a test stopped short of its stop
        d.p.kill()
    shutil.rmtree(tmp, ignore_errors=True)


# ---------------------------------------------------------------- hostile clients
d = Daemon(os.path.join(tmp, "hostile.db"))


# slowloris: 20 connections each trickling a header line; the daemon keeps answering others
def test_slowloris():
    slow = []
    for _ in range(20):
        s = socket.create_connection(("127.0.0.1", d.port))
        s.sendall(b"POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\n")
        slow.append(s)
    t0 = time.monotonic()
    check(healthy(d) and time.monotonic() - t0 < 2 * SLOWDOWN, "slowloris connections do not block others")
    for s in slow:
        s.sendall(b"X-Slow: 1\r\n")
    check(healthy(d), "still answering while slow headers trickle in")
    for s in slow:
        s.close()


# 300 idle connections: still answering, and they cost little memory
def test_idle_connections():
    before = rss_kb(d.p.pid)
    idle = [socket.create_connection(("127.0.0.1", d.port)) for _ in range(300)]
    time.sleep(0.3)
    check(healthy(d), "answering with 300 idle connections open")
    grown = rss_kb(d.p.pid) - before
    if "TSAN_OPTIONS" not in os.environ:  # ThreadSanitizer's shadow memory multiplies every allocation
        check(grown < 16 * 1024, "300 idle connections cost %d KiB (< 16 MiB)" % grown)
    for s in idle:
        s.close()


# pipelined requests on one connection: each answered, in order
def test_pipelined_requests():
    s = socket.create_connection(("127.0.0.1", d.port))
    s.settimeout(10)
    s.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n"
              b"GET /api/v1/presets/quad-suv HTTP/1.1\r\nHost: x\r\n\r\n"
              b"GET /api/v1/nothing HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    data = recv_all(s)
    statuses = [int(code) for code in re.findall(rb"HTTP/1\.1 (\d{3}) ", data)]
    check(statuses == [200, 200, 404], "pipelined requests answered in order: %s" % statuses)


# bodies and values a decoder must refuse, each naming the field
def test_refused_values_name_their_field():
    base = {"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}
    st, b = d.req("POST", "/api/v1/simulate", b'{"preset": "quad-suv", "cycle": "sc\x0003"}')
    check(st == 400 and "control character 0x00" in b["error"]["message"], "a body with a NUL byte is refused: %s" % b)
    st, b = d.req("POST", "/api/v1/simulate", b'{"preset": "quad-suv", "vehicle": {"mass_kg": 1e309}}')
    check(error_names(st, b, (400, 422), "mass_kg"), "1e309 refused naming the field")
    st, b = d.req("POST", "/api/v1/simulate", b'{"preset": "quad-suv", "vehicle": {"mass_kg": 1e-320}}')
    check(error_names(st, b, (422,), "mass_kg"), "a subnormal mass refused naming the field")
    st, b = d.req("POST", "/api/v1/performance", b'{"preset": "quad-suv", "vehicle": {"wind_speed_kmh": -0}}')
    check(st == 200, "-0 is a valid zero")
    st, b = d.req("POST", "/api/v1/simulate", dict(base, cycle="x" * ((1 << 20) - 100)))
    check(error_names(st, b, (422,), "/cycle") and len(json.dumps(b)) < 4096, "a 1 MB string is refused, briefly")
    s = socket.create_connection(("127.0.0.1", d.port))  # beyond the body limit: 413 before the body is read
    s.sendall(b"POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
              b"Content-Length: 2000000\r\n\r\n")
    s.settimeout(10)
    check(s.recv(4096).startswith(b"HTTP/1.1 413"), "a 2 MB body is refused with 413 up front")
    s.close()
    n = 10000
    speeds = ["%.3f" % (50 + 30 * ((i % 200) / 200.0)) for i in range(n)]
    speeds[n // 2] = "NaN"
    body = '{"preset": "quad-suv", "cycle": {"time_s": [%s], "speed_kmh": [%s]}}' % (
        ",".join(str(i) for i in range(n)), ",".join(speeds))
    st, b = d.req("POST", "/api/v1/simulate", body.encode())
    check(st == 400 and "error" in b, "NaN in a 10,000-point cycle is refused (not JSON)")
    speeds[n // 2] = "1e400"
    body = '{"preset": "quad-suv", "cycle": {"time_s": [%s], "speed_kmh": [%s]}}' % (
        ",".join(str(i) for i in range(n)), ",".join(speeds))
    st, b = d.req("POST", "/api/v1/simulate", body.encode())
    check(error_names(st, b, (400, 422), "speed_kmh"), "an infinite speed in a 10,000-point cycle names the field")


# a measured loss map asking for 10^7 cells (3163 x 3163): refused by its axis length
def test_huge_table_refused_by_its_axis():
    axis = list(range(1, 3164))
    table = {"model": "table", "speed_rpm": axis, "torque_nm": axis, "loss_w": [], "idle_loss_w": []}
    spec = {"preset": "quad-suv", "front": {"layout": "independent", "drivetrain": {
        "motor": {"peak_torque_nm": 300, "peak_power_w": 150000, "max_speed_rpm": 16000, "losses": table},
        "gearbox": {"ratio": 9}}}}
    t0 = time.monotonic()
    before = rss_kb(d.p.pid)
    st, b = d.req("POST", "/api/v1/maps", spec)
    check(error_names(st, b, (422,), "speed_rpm"), "a 10^7-cell table is refused naming its axis: %s" % (b,))
    check(rss_kb(d.p.pid) - before < 32 * 1024 and time.monotonic() - t0 < 5 * SLOWDOWN, "and costs bounded memory and time")
    check(healthy(d), "healthy after the hostile requests")
    d.kill(signal.SIGTERM)


# ---------------------------------------------------------------- kill -9 during map writes
def test_kill_9_during_map_writes():
    d = Daemon(DB)
    def post_quietly(sp):
        try:
            d.req("POST", "/api/v1/maps", sp, timeout=30)
        except (OSError, http.client.HTTPException):
            pass  # the daemon died under it: expected


    threads = [threading.Thread(target=post_quietly, args=(sp,)) for sp in specs]
    for t in threads:  # eight cold map builds in flight; the daemon dies while storing them
        t.start()
    time.sleep(0.25)
    d.kill()
    for t in threads:
        t.join(timeout=30)
    con = sqlite3.connect(DB)
    check(con.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "integrity_check after kill -9 during map writes")
    stored = con.execute("SELECT COUNT(*) FROM maps").fetchone()[0]
    con.close()
    d = Daemon(DB)
    maps = [d.req("POST", "/api/v1/maps", sp) for sp in specs]
    check(all(st == 200 for st, _ in maps), "every map served after the restart (%d were stored)" % stored)
    d.kill(signal.SIGTERM)
    fresh = Daemon("")
    same = all(maps_of(fresh.req("POST", "/api/v1/maps", sp)[1]) == maps_of(m[1]) for sp, m in zip(specs, maps))
    fresh.kill(signal.SIGTERM)
    check(same, "maps after the crash equal maps computed without any cache")


# ---------------------------------------------------------------- kill -9 during a job
def test_kill_9_during_a_job():
    d = Daemon(DB, workers=1)
    st, b = d.req("POST", "/api/v1/jobs", {"specs": job_specs})
    jid = b["id"]
    for _ in range(400):
        st, job = d.req("GET", "/api/v1/jobs/%s" % jid)
        if job["done"] >= 1:
            break
        time.sleep(0.05)
    check(job["status"] == "running" and job["done"] < 12, "the job is running when the daemon is killed")
    d.kill()
    con = sqlite3.connect(DB)
    check(con.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "integrity_check after kill -9 during a job")
    con.close()
    d = Daemon(DB, workers=1)
    for _ in range(1200):
        st, job = d.req("GET", "/api/v1/jobs/%s" % jid)
        if job["status"] == "done":
            break
        time.sleep(0.1)
    check(job["status"] == "done" and job["done"] == 12 and len(job["results"]) == 12, "the job finishes after the restart")
    e = [r["results"]["OPT"]["battery_energy_wh"] for r in job["results"]]
    check(max(e) == min(e), "every result of the resumed job is the same (identical specs)")
    d.kill(signal.SIGTERM)


# ---------------------------------------------------------------- the per-request time budget
def test_time_budget():
    d = Daemon("", workers=1, extra=["--budget-s", "0.2"])
    # work well past the budget (36 designs sized and simulated on three cycles: about 0.5 s here
    # in 2026-12; 18 on two took 0.18 s once OPT took fewer evaluations)
    sweep = {"base": {"preset": "quad-suv"}, "requirements": {"accel_0_100_s": 8},
             "sweep": {"ratios": [8, 9, 10.5, 12], "technologies": ["pmsm", "im", "srm"],
                       "front_power_shares": [0.3, 0.5, 0.7], "cycles": ["sc03", "udds", "wltc_class3b"]}}
    answers = []


    def post_sweep():
        t = time.monotonic()
        st, b = d.req("POST", "/api/v1/sizing", sweep)
        answers.append((st, b, time.monotonic() - t))


    threads = [threading.Thread(target=post_sweep) for _ in range(2)]  # one running, one queued behind it
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    check(len(answers) == 2 and all(st == 504 and b["error"]["code"] == "timeout" and el < 2 * SLOWDOWN for st, b, el in answers),
          "a running and a queued request past a 0.2 s budget get 504 in time: %s" % [(a[0], round(a[2], 2)) for a in answers])
    check(healthy(d), "health answers while the abandoned work finishes")
    for _ in range(int(200 * SLOWDOWN)):  # the worker comes back once the abandoned sweeps end
        st, b = d.req("POST", "/api/v1/performance", {"preset": "quad-suv"})
        if st == 200:
            break
        time.sleep(0.1)
    check(st == 200, "the worker serves again after the abandoned work")
    st, metrics = d.req("GET", "/metrics")
    timeouts = int(re.search(rb"evtorque_budget_timeouts_total (\d+)", metrics).group(1))
    check(timeouts >= 2 and b'route="sizing",status="5xx"} 2' in metrics,
          "the 504s are counted in the metrics (later ones: requests queued behind the abandoned work): %s" % [l for l in metrics.split(b"\n") if b"sizing" in l or b"timeouts_total " in l])
    check(d.kill(signal.SIGTERM) == 0, "clean exit (no leak of abandoned requests)")
    st = subprocess.run([EVD, "--budget-s", "soon"], capture_output=True, text=True, timeout=10)
    check(st.returncode == 2 and "--budget-s" in st.stderr, "a bad --budget-s is refused naming the flag")


# ---------------------------------------------------------------- full and read-only disks
def test_full_and_read_only_disks():
    if os.geteuid() != 0:
        print("note: not root, the tmpfs fault cases are skipped")
    else:
        mnt = os.path.join(tmp, "small")
        os.mkdir(mnt)
        # full: 96 KiB holds the empty schema but not one map's row
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", mnt]).returncode != 0:
            print("note: cannot mount tmpfs, the disk fault cases are skipped")
        else:
            try:
                d = Daemon(os.path.join(mnt, "c.db"))
                st, m = d.req("POST", "/api/v1/maps", specs[0])
                check(st == 200 and "traction" in m, "a map is computed on a full database disk")
                st, h = d.req("GET", "/api/v1/health")
                check(h["status"] == "degraded" and h["cache"]["writable"] is False and h["cache"]["write_errors"] >= 1
                      and "full" in h["cache"]["note"], "health says the database is full: %s" % h)
                st, metrics = d.req("GET", "/metrics")
                check(b"evtorque_cache_writable 0" in metrics and b"evtorque_cache_write_errors_total 1" in metrics,
                      "metrics say so too")
                st, m2 = d.req("POST", "/api/v1/maps", specs[0])
                check(st == 200 and maps_of(m2) == maps_of(m), "and the map is served from memory after that")
                d.kill(signal.SIGTERM)
                # read-only: the database file exists, the disk is remounted read-only
                subprocess.run(["umount", mnt], check=True)
                subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", mnt], check=True)
                shutil.copy(DB, os.path.join(mnt, "c.db"))
                subprocess.run(["mount", "-o", "remount,ro", mnt], check=True)
                d = Daemon(os.path.join(mnt, "c.db"))
                st, m = d.req("POST", "/api/v1/maps", specs[1])
                check(st == 200 and "traction" in m, "a map is computed on a read-only database disk")
                st, h = d.req("GET", "/api/v1/health")
                check(h["status"] == "degraded" and h["cache"]["writable"] is False and h["cache"].get("note"),
                      "health says the database is not usable: %s" % h)
                st, b = d.req("POST", "/api/v1/jobs", {"specs": job_specs[:1]})
                check(st == 503 and b["error"]["code"] == "no_database", "a job is refused with 503 and why")
                d.kill(signal.SIGTERM)
            finally:
                subprocess.run(["umount", mnt])



# ---------------------------------------------------------------- a corrupted database file
# Page 2 of the database is the root of the maps table (schema order: sqlite_master, maps,
# its key index, jobs, sqlite_sequence). Filling it with garbage makes PRAGMA quick_check fail
# while the jobs table's page stays readable: the daemon must notice at start, move the file
# aside, rebuild the maps and keep the job.
def test_corrupt_database_moved_aside():
    db = os.path.join(tmp, "corrupt.db")
    d = Daemon(db, workers=1)
    spec = {"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}
    st, b = d.req("POST", "/api/v1/jobs", {"specs": [spec]})
    jid = b["id"]
    job = d.wait_job(jid)
    st, m1 = d.req("POST", "/api/v1/maps", {"preset": "quad-suv"})
    st, h = d.req("GET", "/api/v1/health")
    check(h["cache"]["integrity"] == "ok" and "integrity_note" not in h["cache"], "a clean database: integrity ok")
    check(d.kill(signal.SIGTERM) == 0, "SIGTERM: exit 0")
    con = sqlite3.connect(db)
    page = con.execute("PRAGMA page_size").fetchone()[0]
    root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = 'maps'").fetchone()[0]
    jobs_root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = 'jobs'").fetchone()[0]
    con.close()
    check(root != jobs_root, "the maps and jobs tables have their own pages")
    with open(db, "r+b") as f:
        f.seek((root - 1) * page)
        f.write(bytes([0xA5]) * page)
    con = sqlite3.connect(db)
    try:
        damaged = con.execute("PRAGMA quick_check").fetchone()[0] != "ok"
    except sqlite3.DatabaseError:
        damaged = True
    check(damaged, "the damaged file fails quick_check")
    con.close()
    d = Daemon(db, workers=1)
    st, h = d.req("GET", "/api/v1/health")
    note = h["cache"].get("integrity_note", "")
    aside = [n for n in os.listdir(tmp) if n.startswith("corrupt.db.corrupt-") and not n.endswith("-wal")]
    check(h["cache"]["integrity"] == "rebuilt" and "moved aside" in note and "jobs kept: 1" in note,
          "health says the database was moved aside and the job kept: %s" % note)
    check(len(aside) == 1 and aside[0] in note, "the damaged file is kept aside, named in the note")
    st, job = d.req("GET", "/api/v1/jobs/%s" % jid)
    check(st == 200 and job["status"] == "done" and len(job["results"]) == 1, "the job survives")
    st, m2 = d.req("POST", "/api/v1/maps", {"preset": "quad-suv"})
    check(st == 200 and m2["cache"] == "miss" and maps_of(m2) == maps_of(m1), "the maps are rebuilt, equal to before")
    d.kill(signal.SIGTERM)
    con = sqlite3.connect(db)
    check(con.execute("PRAGMA quick_check").fetchone()[0] == "ok", "the new database is clean")
    con.close()
