#!/usr/bin/env python3
"""The daemon against its contract (DESIGN.md), on 127.0.0.1 and a port picked here: every
endpoint, results equal to the CLI's, the map cache (miss, hit, a corrupted row recomputed,
surviving a restart, one build for 20 concurrent cold requests), 40+ hostile requests each
answered with the right status and a JSON error, jobs surviving a restart, SIGTERM drain.
Run by pytest (ctest): EVTORQUED, EVTORQUE and EVTORQUE_ROOT in the environment."""
import contextlib, http.client, json, os, re, shutil, signal, socket, sqlite3, subprocess, sys, tempfile, threading, time

from harness import SLOWDOWN, DaemonProcess, check, free_port, recv_all

EVD, EVT, ROOT = os.environ["EVTORQUED"], os.environ["EVTORQUE"], os.environ["EVTORQUE_ROOT"]


tmp = tempfile.mkdtemp()
DB = os.path.join(tmp, "cache.db")


class Daemon(DaemonProcess):
    def __init__(self):
        super().__init__(EVD, ["--db", DB, "--workers", "2", "--static", os.path.join(ROOT, "static")], os.path.join(tmp, "log%d"))

    def req(self, method, path, body=None, ctype="application/json", headers=None):
        st, h, raw = self.raw(method, path, body, ctype, headers)
        return st, h.get("content-type", ""), raw

    def get(self, path):
        return self.req("GET", path)

    def json(self, method, path, body=None):
        st, ct, raw = self.req(method, path, body)
        return st, json.loads(raw)


def cli(args, spec):
    f = os.path.join(tmp, "spec.json")
    with open(f, "w") as fh:
        json.dump(spec, fh)
    r = subprocess.run([EVT] + args + [f], capture_output=True, text=True, timeout=120)
    return json.loads(r.stdout)


@contextlib.contextmanager
def own_daemon(*args):
    """A daemon of the test's own on a free port (memory only unless args say otherwise),
    stopped with SIGTERM afterwards; yields the port."""
    port = free_port()
    p = subprocess.Popen([EVD, "--port", str(port)] + list(args), stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    try:
        yield port
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=60 * SLOWDOWN)


def call_port(port, method, path, body=None, timeout=60):
    """One JSON request to a daemon a test started itself, retried while it is coming up."""
    for _ in range(200):
        try:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout * SLOWDOWN)
            c.request(method, path, body=json.dumps(body) if body is not None else None,
                      headers={"Content-Type": "application/json"} if body is not None else {})
            r = c.getresponse()
            return r.status, json.loads(r.read())
        except ConnectionRefusedError:
            time.sleep(0.05)
    raise SystemExit("daemon on port %d did not come up" % port)


d = Daemon()
shared = {}  # what a later test checks again: the first map, the job


def teardown_module():
    if d.p.poll() is None:
        d.p.kill()
    shutil.rmtree(tmp, ignore_errors=True)


# every endpoint: status, content type, fields
def test_endpoints():
    st, ct, raw = d.get("/api/v1/health")
    h = json.loads(raw)
    check(st == 200 and ct.startswith("application/json") and h["status"] == "ok" and h["version"], "health")
    check(h["cache"]["persistent"] is True, "health: the SQLite cache is in use")
    st, body = d.json("GET", "/api/v1/presets")
    check(st == 200 and any(p["name"] == "quad-suv" for p in body), "presets")
    st, body = d.json("GET", "/api/v1/presets/model3-awd")
    check(st == 200 and body["vehicle"]["mass_kg"] == 1928, "one preset")
    st, body = d.json("GET", "/api/v1/cycles")
    check(st == 200 and len(body) == 13, "cycles")
    st, body = d.json("GET", "/api/v1/cycles/udds")
    check(st == 200 and len(body["speed_kmh"]) == 1370, "one cycle")
    st, body = d.json("GET", "/api/v1/schema/spec")
    check(st == 200 and body["$schema"].startswith("https://json-schema.org/draft/2020-12"), "schema")
    with open(os.path.join(ROOT, "schema", "spec.json")) as f:
        check(json.load(f) == body, "served schema equals schema/spec.json")
    st, ct, raw = d.get("/api/v1/schema/simulate-result")
    with open(os.path.join(ROOT, "schema", "simulate-result.json")) as f:
        check(st == 200 and json.loads(raw) == json.load(f), "result schemas are served from schema/")
    check(d.get("/api/v1/schema/..%2fetc")[0] == 404, "schema names are checked")
    st, body = d.json("GET", "/api/v1/openapi.json")
    check(st == 200 and "/api/v1/simulate" in body["paths"] and "post" in body["paths"]["/api/v1/simulate"], "openapi")
    st, ct, raw = d.get("/metrics")
    check(st == 200 and ct.startswith("text/plain") and b"evtorque_requests_total" in raw, "metrics")
    check(b"evtorque_cache_model_bytes 0\n" in raw, "metrics: no model built yet")
    st, ct, raw = d.get("/")
    check(st == 200 and ct.startswith("text/html") and b"evtorque" in raw, "dashboard index")
    st, ct, raw = d.get("/style.css")
    check(st == 200 and ct.startswith("text/css"), "static MIME type")


# the same results as the CLI, byte for byte after the volatile fields
def test_same_results_as_the_cli():
    cases = [("simulate", "/api/v1/simulate", {"preset": "quad-suv", "cycle": "udds", "strategies": ["ED", "ICA", "OPT"]}),
             ("map", "/api/v1/maps", {"preset": "model3-awd"}),
             ("losses", "/api/v1/losses", {"preset": "model3-awd"}),
             ("perf", "/api/v1/performance", {"preset": "quad-suv"}),
             ("size", "/api/v1/sizing", {"base": {"preset": "quad-suv"}, "requirements": {"accel_0_100_s": 7, "range_km": 300}})]
    for cmd, path, spec in cases:
        st, body = d.json("POST", path, spec)
        mine = cli([cmd], spec)
        body.pop("cache", None)
        if "maps" in body:
            body["maps"].pop("cache", None)
        check(st == 200 and json.dumps(body, sort_keys=True) == json.dumps(mine, sort_keys=True),
              "%s: daemon and CLI agree" % cmd)


# the map cache: miss, then hit with identical content; another spec, another key
def test_map_cache():
    spec_a = {"preset": "quad-suv", "options": {"front_ratio_min": 0.4}}
    st, m1 = d.json("POST", "/api/v1/maps", spec_a)
    st, m2 = d.json("POST", "/api/v1/maps", spec_a)
    check(m1["cache"] == "miss" and m2["cache"] == "hit", "miss then hit")
    check(m1["traction"] == m2["traction"] and m1["key"] == m2["key"], "a hit serves identical content")
    st, m3 = d.json("POST", "/api/v1/maps", {"preset": "quad-suv", "options": {"front_ratio_min": 0.3}})
    check(m3["key"] != m1["key"], "another spec, another key")
    # the models built for them are held: a physical PMSM's table alone is 121 x 121 nodes of five
    # doubles (docs/drivetrain.md)
    raw = d.get("/metrics")[2].decode()
    held = [int(l.split()[1]) for l in raw.splitlines() if l.startswith("evtorque_cache_model_bytes ")]
    check(len(held) == 1 and held[0] >= 121 * 121 * 5 * 8, "metrics: the models' bytes %s" % held)
    shared.update(spec_a=spec_a, m1=m1)


# 20 concurrent identical cold requests build the map once
def test_concurrent_cold_requests_build_once():
    def misses():
        raw = d.get("/metrics")[2].decode()
        return int(next(l.split()[1] for l in raw.splitlines() if l.startswith("evtorque_cache_misses_total")))
    before = misses()
    cold = {"preset": "quad-suv", "vehicle": {"wheel_radius_m": 0.35}}
    res = []
    threads = [threading.Thread(target=lambda: res.append(d.json("POST", "/api/v1/maps", cold)))
               for _ in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    check(len(res) == 20 and all(s == 200 for s, _ in res), "20 concurrent requests answered")
    check(misses() - before == 1, "20 concurrent cold requests: one build (%d)" % (misses() - before))
    check(len({json.dumps(b["traction"]) for _, b in res}) == 1, "all 20 got the same map")


# hostile and malformed requests: the right status, a JSON error, and health after each
# with 40 workers, 40 concurrent distinct cold specs all fit the model cache (none 503 busy)
def test_cache_holds_every_worker():
    with own_daemon("--db", "", "--workers", "40") as port:
        for _ in range(200):
            try:
                c = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
                c.request("GET", "/api/v1/health")
                if c.getresponse().status == 200:
                    break
            except OSError:
                time.sleep(0.05)
        res = []
        def one(i):
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=120 * SLOWDOWN)
            spec = {"preset": "quad-suv", "vehicle": {"wheel_radius_m": 0.30 + 0.001 * i},
                    "cycle": {"time_s": [0, 150, 300], "speed_kmh": [0, 60, 0]}, "strategies": ["OPT"]}
            c.request("POST", "/api/v1/simulate", body=json.dumps(spec), headers={"Content-Type": "application/json"})
            res.append(c.getresponse().status)
            c.close()
        threads = [threading.Thread(target=one, args=(i,)) for i in range(40)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        check(sorted(res) == [200] * 40, "40 distinct cold specs on 40 workers: all 200 (%s)" % sorted(set(res)))


def test_hostile_requests():
    long_cycle = {"preset": "quad-suv", "cycle": {"time_s": list(range(300000)), "speed_kmh": [0] * 300000}}
    bad = [
        ("POST", "/api/v1/simulate", b'{"preset": "quad-suv",', None, 400),
        ("POST", "/api/v1/simulate", b"", None, 400),
        ("POST", "/api/v1/simulate", b"[" * 5000, None, 400),
        ("POST", "/api/v1/simulate", b'{"a": ' * 2000 + b"1" + b"}" * 2000, None, 400),
        ("POST", "/api/v1/simulate", b'{"preset": "quad-suv"} trailing', None, 400),
        ("POST", "/api/v1/simulate", b'\x00\x01\x02', None, 400),
        ("POST", "/api/v1/simulate", b'{"preset": "quad-suv", "vehicle": {"mass_kg": 1e999}}', None, 422),
        ("POST", "/api/v1/simulate", b'{"preset": "quad-suv", "vehicle": {"mass_kg": -0}}', None, 422),
        ("POST", "/api/v1/simulate", b'{"preset": "quad-suv", "vehicle": {"mass_kg": 1e-320}}', None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "vehicle": {"mass_kg": "heavy"}}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "vehicle": {"mass_kg": -1}}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "vehicle": {"wheel_radius_m": 50}}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "nope"}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "cycle": "moon"}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "strategies": ["XX"]}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "extra": 1}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "name": "x" * 1000000}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "cycle": {"time_s": [0, 1], "speed_kmh": [0, float("nan")]}}, None, 400),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "cycle": {"time_s": [0, 1, 1], "speed_kmh": [0, 1, 0]}}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "options": {"dt_s": 0.00001}}, None, 422),
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "options": {"model": "forward"},
                                      "cycle": {"time_s": [0, 30000], "speed_kmh": [0, 0]}}, None, 422),
        # traced or not, at most 2,000,000 steps (traces are thinned as they are written)
        ("POST", "/api/v1/simulate", {"preset": "quad-suv", "options": {"traces": True, "dt_s": 0.01},
                                      "cycle": {"time_s": [0, 30000], "speed_kmh": [0, 0]}}, None, 422),
        ("POST", "/api/v1/simulate", [], None, 422),
        ("POST", "/api/v1/simulate", "a string", None, 422),
        ("POST", "/api/v1/simulate", 12, None, 422),
        ("POST", "/api/v1/simulate", None, None, 415),
        ("POST", "/api/v1/simulate", b"{}", "text/plain", 415),
        ("POST", "/api/v1/simulate", b"{}", "application/x-www-form-urlencoded", 415),
        ("POST", "/api/v1/maps", b"{}", "", 415),
        ("POST", "/api/v1/maps", {"preset": "quad-suv", "front": {"layout": "none"}, "rear": {"layout": "none"}}, None, 422),
        ("POST", "/api/v1/losses", {"vehicle": {}}, None, 422),
        ("POST", "/api/v1/performance", {"preset": "quad-suv", "vehicle": {"adhesion": 0}}, None, 422),
        ("GET", "/api/v1/simulate", None, None, 405),
        ("PUT", "/api/v1/maps", b"{}", None, 405),
        ("DELETE", "/api/v1/health", None, None, 405),
        ("GET", "/api/v1/nowhere", None, None, 404),
        ("GET", "/api/v1/presets/nope", None, None, 404),
        ("GET", "/api/v1/cycles/nope", None, None, 404),
        ("GET", "/api/v1/schema/nope", None, None, 404),
        ("GET", "/api/v1/jobs/999999", None, None, 404),
        ("GET", "/api/v1/jobs/abc", None, None, 404),
        ("POST", "/api/v1/jobs", {"specs": []}, None, 422),
        ("POST", "/api/v1/jobs", {"specs": [{}] * 1001}, None, 422),
        ("POST", "/api/v1/jobs", {"nothing": 1}, None, 422),
        ("GET", "/nothing-here.html", None, None, 404),
        ("GET", "/../../../../etc/passwd", None, None, 404),
    ]
    for method, path, b, ct, want in bad:
        try:
            data = b if isinstance(b, (bytes, type(None))) else json.dumps(b).encode()
            st, rct, raw = d.req(method, path, data, ctype=ct if ct is not None else "application/json")
        except (ConnectionError, http.client.HTTPException) as e:
            st, rct, raw = None, "", str(e).encode()
        try:
            err = json.loads(raw)["error"]
            ok = bool(err["code"]) and "message" in err and "path" in err
        except (ValueError, KeyError, TypeError):
            ok = False
        check(st == want and ok, "%s %s -> %s (wanted %d with a JSON error): %r" % (method, path[:40], st, want, raw[:80]))
        check(d.get("/api/v1/health")[0] == 200, "health after %s %s" % (method, path[:40]))
    # a 10 MB body announced by Content-Length is refused from the headers, before it is sent
    c = socket.create_connection(("127.0.0.1", d.port), timeout=10)
    c.sendall(b"POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
              b"Content-Length: %d\r\nConnection: close\r\n\r\n" % (10 << 20))
    got = c.recv(65536)
    c.close()
    check(got.startswith(b"HTTP/1.1 413") and b'"too_large"' in got, "10 MB body: 413 from the headers")
    check(d.get("/api/v1/health")[0] == 200, "health after a 10 MB body")
    # ... and a chunked body without a length is cut off once it passes 1 MiB
    c = socket.create_connection(("127.0.0.1", d.port), timeout=20)
    c.sendall(b"POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
              b"Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n")
    try:
        for _ in range(18):
            c.sendall(b"10000\r\n" + b" " * 65536 + b"\r\n")
        c.sendall(b"0\r\n\r\n")
    except OSError:
        pass
    got = recv_all(c)
    check(got.startswith(b"HTTP/1.1 413"), "chunked 1.1 MiB body: 413 (%r)" % got[:30])
    check(d.get("/api/v1/health")[0] == 200, "health after a chunked oversize body")
    check(len(bad) + 2 >= 40, "at least 40 hostile requests (%d)" % (len(bad) + 2))
    # the 422 names the JSON path
    st, body = d.json("POST", "/api/v1/simulate", {"preset": "quad-suv", "vehicle": {"mass_kg": -1}})
    check(body["error"]["path"] == "/vehicle/mass_kg", "422 names the path")


# traversal through raw sockets (no client-side normalisation); a slow client does not block others
def test_traversal_and_slow_clients():
    for p in ("/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/static/../../../etc/passwd", "/..%2f..%2fetc/passwd"):
        c = socket.create_connection(("127.0.0.1", d.port), timeout=10)
        c.sendall(("GET %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n" % p).encode())
        got = recv_all(c)
        check(b"root:" not in got and b" 404 " in got.split(b"\r\n")[0], "traversal refused: %s" % p)
    slow = socket.create_connection(("127.0.0.1", d.port), timeout=10)
    slow.sendall(b"POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{")
    check(d.get("/api/v1/health")[0] == 200, "a slow client does not block others")
    slow.close()


# a symlink out of the static directory is refused
def test_symlinks_out_of_static():
    link_dir = tempfile.mkdtemp()
    shutil.copy(os.path.join(ROOT, "static", "index.html"), link_dir)
    os.symlink("/etc/passwd", os.path.join(link_dir, "passwd.txt"))
    os.mkfifo(os.path.join(link_dir, "pipe.js"))  # would block a reader with no writer
    os.mkdir(os.path.join(link_dir, "sub"))
    port2 = free_port()
    p2 = subprocess.Popen([EVD, "--port", str(port2), "--db", "", "--static", link_dir],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)
    c = http.client.HTTPConnection("127.0.0.1", port2, timeout=10)
    c.request("GET", "/passwd.txt")
    r = c.getresponse()
    check(r.status == 404 and b"root:" not in r.read(), "no symlinks out of the static directory")
    for path in ("/pipe.js", "/sub"):  # regular files only; health answers at once meanwhile
        t0 = time.monotonic()
        c.request("GET", path)
        r = c.getresponse()
        body = r.read()
        check(r.status == 404 and json.loads(body)["error"]["code"] == "not_found" and
              time.monotonic() - t0 < 2 * SLOWDOWN, "%s: 404, not a hang or an empty 200" % path)
    c.request("GET", "/api/v1/health")
    hh = json.loads(c.getresponse().read())
    check(hh["cache"]["persistent"] is False and "note" in hh["cache"], "--db '' says it caches in memory")
    p2.send_signal(signal.SIGTERM)
    check(p2.wait(timeout=20) == 0, "second daemon exits 0")
    shutil.rmtree(link_dir, ignore_errors=True)


# a bearer token for the POST routes; CORS only when configured; remote binding needs a flag
def test_token_cors_and_remote_binding():
    tok = os.path.join(tmp, "token")
    with open(tok, "w") as f:
        f.write("s3cret-token-0123456789\n")
    port3 = free_port()
    p3 = subprocess.Popen([EVD, "--port", str(port3), "--db", "", "--token-file", tok, "--cors-origin", "http://localhost:3000"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)
    def raw(port, method, path, body=None, headers=None):
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        out = (r.status, dict(r.getheaders()), r.read())
        c.close()
        return out
    st, hd, body = raw(port3, "POST", "/api/v1/performance", b'{"preset": "quad-suv"}', {"Content-Type": "application/json"})
    check(st == 401 and json.loads(body)["error"]["code"] == "unauthorized", "POST without the token: 401")
    st, hd, body = raw(port3, "POST", "/api/v1/performance", b'{"preset": "quad-suv"}',
                       {"Content-Type": "application/json", "Authorization": "Bearer wrong-token-0123456789"})
    check(st == 401, "POST with a wrong token: 401")
    st, hd, body = raw(port3, "POST", "/api/v1/performance", b'{"preset": "quad-suv"}',
                       {"Content-Type": "application/json", "Authorization": "Bearer s3cret-token-0123456789"})
    check(st == 200 and hd.get("Access-Control-Allow-Origin") == "http://localhost:3000", "POST with the token: 200, CORS header")
    st, hd, body = raw(port3, "GET", "/api/v1/health")
    check(st == 200, "GET routes need no token")
    st, hd, body = raw(port3, "GET", "/api/v1/jobs/1")
    check(st == 401, "a job's results are a user's data: the token is needed to read them too")
    st, hd, body = raw(port3, "GET", "/api/v1/jobs/1", headers={"Authorization": "Bearer s3cret-token-0123456789"})
    check(st == 404, "with the token, an unknown job is 404")
    st, hd, body = raw(port3, "GET", "/api/v1/jobs")
    check(st == 401, "the job list needs the token")
    st, hd, body = raw(port3, "DELETE", "/api/v1/jobs/" + "0" * 32)
    check(st == 401, "deleting a job needs the token")
    st, hd, body = raw(port3, "OPTIONS", "/api/v1/simulate")
    check(st == 204 and "POST" in hd.get("Access-Control-Allow-Methods", ""), "CORS preflight when configured")
    p3.send_signal(signal.SIGTERM)
    p3.wait(timeout=20)
    st, hd, body = raw(d.port, "GET", "/api/v1/health")
    check("Access-Control-Allow-Origin" not in hd and "Server" not in hd, "no CORS and no Server header by default")
    st, hd, body = raw(d.port, "OPTIONS", "/api/v1/simulate")
    check(st == 405, "no preflight without a configured origin")
    rr = subprocess.run([EVD, "--bind", "0.0.0.0", "--port", str(free_port()), "--db", ""], capture_output=True, text=True, timeout=10)
    check(rr.returncode == 2 and "--allow-remote" in rr.stderr, "binding beyond loopback needs --allow-remote")


# a job: 202 and an id, progress, results
def test_job():
    # the runner takes two specs at a time, stepped together where they can be (the last two:
    # two cars, one cycle); each result is what the CLI gives for it alone
    specs = [{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED", "SA"]},
             {"preset": "quad-suv", "vehicle": {"mass_kg": -3}},
             {"preset": "model3-awd", "cycle": "us06", "strategies": ["ED"]},
             {"preset": "quad-suv", "cycle": "us06", "strategies": ["ED", "ICA"], "vehicle": {"mass_kg": 2300}}]
    st, body = d.json("POST", "/api/v1/jobs", {"specs": specs})
    check(st == 202 and re.fullmatch(r"[0-9a-f]{32}", body["id"]) and body["status"] == "queued",
          "job accepted with a 128-bit random id: %s" % body["id"])
    jid = body["id"]
    job = d.wait_job(jid)
    check(job["status"] == "done" and job["done"] == 4 and job["progress"] == 1.0, "job done")
    check("error" in job["results"][1] and job["results"][1]["error"]["path"] == "/vehicle/mass_kg", "job keeps its bad spec's error")
    check(job["results"][0]["results"]["ED"]["battery_energy_wh"] == cli(["simulate"], specs[0])["results"]["ED"]["battery_energy_wh"],
          "job result equals the CLI")
    for i in (2, 3):
        check(job["results"][i]["results"] == cli(["simulate"], specs[i])["results"],
              "job result %d (stepped with its neighbour) equals the CLI's alone" % i)
    shared.update(jid=jid, job=job)


# jobs listed newest first and paged; a queued or running job cancelled, a finished one deleted
def test_jobs_list_cancel_delete():
    slow = {"specs": [{"preset": "quad-suv", "strategies": ["OPT"]}] * 6}
    st, a = d.json("POST", "/api/v1/jobs", {"specs": [{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}]})
    st, b = d.json("POST", "/api/v1/jobs", slow)
    st, lst = d.json("GET", "/api/v1/jobs?limit=2")
    ids = [j["id"] for j in lst["jobs"]]
    check(st == 200 and ids == [b["id"], a["id"]] and lst["limit"] == 2 and lst["total"] >= 2,
          "GET /api/v1/jobs: newest first, limit 2 (%s)" % ids)
    st, page2 = d.json("GET", "/api/v1/jobs?limit=1&offset=1")
    check(st == 200 and [j["id"] for j in page2["jobs"]] == [a["id"]], "offset 1, limit 1: the second newest")
    for q in ("limit=0", "limit=101", "offset=-1", "limit=abc"):
        st, e = d.json("GET", "/api/v1/jobs?" + q)
        check(st == 422 and e["error"]["code"] == "out_of_range", "GET /api/v1/jobs?%s: 422" % q)
    st, c = d.json("DELETE", "/api/v1/jobs/%s" % b["id"])
    check(st == 200 and c["status"] == "cancelled", "DELETE a queued or running job: cancelled")
    for _ in range(600):
        st, jb = d.json("GET", "/api/v1/jobs/%s" % b["id"])
        st2, ja = d.json("GET", "/api/v1/jobs/%s" % a["id"])
        if ja["status"] == "done":
            break
        time.sleep(0.05)
    check(jb["status"] == "cancelled" and jb["done"] < 6, "the cancelled job stays cancelled (%d of 6 done)" % jb["done"])
    check(ja["status"] == "done" and len(ja["results"]) == 1, "the job before it finished")
    st, c = d.json("DELETE", "/api/v1/jobs/%s" % a["id"])
    check(st == 200 and c["status"] == "deleted", "DELETE a finished job: deleted")
    st, _ = d.json("GET", "/api/v1/jobs/%s" % a["id"])
    check(st == 404, "a deleted job is 404")
    st, _ = d.json("DELETE", "/api/v1/jobs/%s" % a["id"])
    check(st == 404, "deleting it again: 404")
    for bad in ("1", "0" * 31, "G" * 32, "0" * 33):
        st, _ = d.json("GET", "/api/v1/jobs/%s" % bad)
        check(st == 404, "a malformed id (%s) is 404" % bad)


# at most 64 jobs queued or running: the 65th is 429 with a clear error
def test_job_queue_cap():
    with own_daemon("--db", os.path.join(tmp, "cap.db"), "--workers", "1") as port:
        def call(method, path, body=None):
            return call_port(port, method, path, body)
        slow = {"specs": [{"preset": "quad-suv", "cycle": "wltc_class3b", "strategies": ["OPT"]}] * 50}
        got = [call("POST", "/api/v1/jobs", slow) for _ in range(65)]
        check(all(st == 202 for st, _ in got[:64]), "64 jobs accepted")
        st, e = got[64]
        check(st == 429 and e["error"]["code"] == "too_many_jobs" and "at most 64" in e["error"]["message"],
              "the 65th: 429 too_many_jobs (%d %s)" % (st, e))
        st, c = call("DELETE", "/api/v1/jobs/%s" % got[0][1]["id"])
        st, ok = call("POST", "/api/v1/jobs", slow)
        check(st == 202, "after one is cancelled, a new job fits again")


# --jobs-max-mb 1: a 0.6 MB job fits, a second is 507 storage_full naming the bytes; deleting
# the first makes room again
def test_job_storage_cap():
    with own_daemon("--db", os.path.join(tmp, "bytes.db"), "--jobs-max-mb", "1") as port:
        def call(method, path, body=None):
            return call_port(port, method, path, body)
        big = {"specs": [{"preset": "quad-suv", "note": "x" * 1000}] * 600}
        st, a = call("POST", "/api/v1/jobs", big)
        check(st == 202, "a 0.6 MB job fits under 1 MiB")
        st, e = call("POST", "/api/v1/jobs", big)
        check(st == 507 and e["error"]["code"] == "storage_full" and "at most 1048576" in e["error"]["message"],
              "the second: 507 storage_full (%d %s)" % (st, e))
        for _ in range(600):
            st, j = call("GET", "/api/v1/jobs/%s" % a["id"])
            if j["status"] == "done":
                break
            time.sleep(0.05)
        check(j["status"] == "done" and len(j["results"]) == 600 and all("error" in r for r in j["results"]),
              "the first finished, each bad spec's error in place")
        call("DELETE", "/api/v1/jobs/%s" % a["id"])
        st, _ = call("POST", "/api/v1/jobs", big)
        check(st == 202, "after deleting the first, the job fits again")


# SIGTERM with more work than the drain allows: new connections refused at once, what is left
# at --drain-s answered 503, the running job left queued for the next start, exit 0 on time
def test_sigterm_deadline():
    db = os.path.join(tmp, "drain.db")
    port = free_port()
    args = [EVD, "--port", str(port), "--db", db, "--workers", "1", "--drain-s", "3"]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    def call(method, path, body=None):
        return call_port(port, method, path, body, timeout=120)
    # about 0.8 s each (2026-12): twelve on one worker are far from done at the 3 s deadline
    slow = {"preset": "quad-suv", "cycle": "wltc_class3b", "options": {"model": "forward", "dt_s": 0.002},
            "strategies": ["OPT"]}
    st, job = call("POST", "/api/v1/jobs", {"specs": [slow] * 20})
    res = []
    threads = [threading.Thread(target=lambda: res.append(call("POST", "/api/v1/simulate", slow)[0])) for _ in range(12)]
    for t in threads:
        t.start()
    time.sleep(1.0)
    t0 = time.time()
    p.send_signal(signal.SIGTERM)
    time.sleep(0.3)
    try:
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
        refused = False
    except OSError:
        refused = True
    check(refused, "during the drain a new connection is refused, not left hanging")
    rc = p.wait(timeout=60 * SLOWDOWN)
    took = time.time() - t0
    for t in threads:
        t.join()
    err = p.stderr.read()
    check(rc == 0, "exit 0 after the drain")
    check(took < 3 + 1 + 2 * SLOWDOWN, "exit within the 3 s drain plus the 1 s grace (%.1f s)" % took)
    check(len(res) == 12 and 503 in res and set(res) <= {200, 503},
          "every request answered: 200 if done in time, 503 after the deadline (%s)" % sorted(res))
    check("answered 503 at the 3 s deadline" in err, "the log says what was cut: %s" % err[-300:])
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        st, j = call("GET", "/api/v1/jobs/%s" % job["id"])
        check(st == 200 and j["status"] in ("queued", "running") and j["total"] == 20,
              "the job cut by the drain is queued again after the restart (%s)" % j.get("status"))
        call("DELETE", "/api/v1/jobs/%s" % job["id"])
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=60 * SLOWDOWN)


# 150 concurrent connections on 2 workers wait their turn: the queue holds as many requests as
# the daemon accepts connections (512), so none is refused 503
def test_concurrent_connections_wait_their_turn():
    spec = {"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}
    res = []
    def one():
        st, _ = d.json("POST", "/api/v1/simulate", spec)
        res.append(st)
    threads = [threading.Thread(target=one) for _ in range(150)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    check(sorted(res) == [200] * 150, "150 concurrent requests on 2 workers: all 200 (%s)" % sorted(set(res)))


# The cache key cannot go stale: every field of the spec changed in turn, each answered by the
# daemon after its cache is warm with the base spec, equals what the CLI computes from scratch
def test_cache_key_covers_every_field():
    base = cli(["simulate"], {"preset": "quad-suv", "cycle": "sc03", "strategies": ["CA", "ICA"]})["spec"]
    d.json("POST", "/api/v1/simulate", base)  # warm
    def leaves(v, path=()):
        if isinstance(v, dict):
            for k, x in v.items():
                yield from leaves(x, path + (k,))
        elif isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            yield path, v
        elif not isinstance(v, list):
            yield path, v
    def changed(v):
        if isinstance(v, bool):
            return not v
        if isinstance(v, (int, float)):
            return v * 1.07 if v else 0.01
        if isinstance(v, list):
            return [x * 1.07 for x in v]
        return None
    def put(spec, path, v):
        spec = json.loads(json.dumps(spec))
        o = spec
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = v
        return spec
    strings = {("options", "primary_axle"): "rear", ("options", "braking_distribution"): "r13h",
               ("front", "drivetrain", "gearbox", "decoupler"): "motor_side",
               ("front", "drivetrain", "motor", "technology"): "im"}
    tried, differ = 0, []
    for path, v in leaves(base):
        new = strings.get(path, changed(v))
        if new is None or path in (("strategies",), ("cycle",), ("name",)) or path[0] in ("strategies", "cycle"):
            continue
        spec = put(base, path, new)
        st, got = d.json("POST", "/api/v1/simulate", spec)
        f = os.path.join(tmp, "field.json")
        with open(f, "w") as fh:
            json.dump(spec, fh)
        r = subprocess.run([EVT, "simulate", f], capture_output=True, text=True, timeout=120)
        want = json.loads(r.stdout if r.returncode == 0 else r.stderr)
        tried += 1
        if st == 200:
            same = "results" in want and got["results"] == want["results"] and got["spec"] == want["spec"]
        else:
            same = "error" in want and got["error"]["code"] == want["error"]["code"]
        if not same:
            differ.append("/".join(path))
    check(tried > 60, "%d fields changed in turn" % tried)
    check(not differ, "the daemon (warm cache) answers like the CLI for every changed field: differ %s" % differ)


# 30 clients send a long request and hang up: the queued ones are dropped, not computed
def test_hung_up_clients_are_not_computed():
    with own_daemon("--db", "", "--workers", "1") as port:
        for _ in range(200):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.05)
        spec = json.dumps({"preset": "quad-suv", "cycle": "wltc_class3b", "options": {"model": "forward"},
                           "strategies": ["OPT"]}).encode()
        req = (b"POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
               b"Content-Length: %d\r\n\r\n" % len(spec)) + spec
        for _ in range(30):
            s = socket.create_connection(("127.0.0.1", port))
            s.sendall(req)
            s.close()
        time.sleep(0.2)
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=120 * SLOWDOWN)
        c.request("POST", "/api/v1/simulate", body=json.dumps({"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}),
                  headers={"Content-Type": "application/json"})
        st = c.getresponse().status
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=30 * SLOWDOWN)
        c.request("GET", "/metrics")
        m = c.getresponse().read().decode()
        sims = int(next(l.split()[1] for l in m.splitlines() if l.startswith("evtorque_simulations_total")))
        gone = int(next(l.split()[1] for l in m.splitlines() if l.startswith("evtorque_hung_up_total")))
        check(st == 200, "the next client is answered")
        check(sims <= 3 and gone >= 28, "hung-up requests dropped from the queue: %d simulated, %d dropped" % (sims, gone))


# a sweep as a job
def test_sweep_job():
    swreq = {"base": {"preset": "quad-suv"}, "requirements": {"accel_0_100_s": 8},
             "sweep": {"ratios": [10.5], "technologies": ["pmsm", "im"], "cycles": ["sc03"]}}
    st, body = d.json("POST", "/api/v1/jobs", {"sweep": swreq})
    check(st == 202, "sweep job accepted")
    sj = d.wait_job(body["id"])
    check(sj["status"] == "done" and len(sj["results"][0]["points"]) == 2 and "pareto" in sj["results"][0], "sweep job result")
    st, body = d.json("POST", "/api/v1/jobs", {"sweep": swreq, "specs": []})
    check(st == 422 and body["error"]["path"] == "/sweep", "a job is specs or a sweep, not both")


# SIGTERM drains and exits 0; the cache and the job survive the restart
def test_sigterm_drains_and_state_survives():
    global d
    spec_a, m1, jid, job = shared["spec_a"], shared["m1"], shared["jid"], shared["job"]
    check(d.stop() == 0, "SIGTERM: exit 0")
    d = Daemon()
    st, m4 = d.json("POST", "/api/v1/maps", spec_a)
    check(m4["cache"] == "hit" and m4["traction"] == m1["traction"], "the map cache survives a restart")
    st, job2 = d.json("GET", "/api/v1/jobs/%s" % jid)
    check(st == 200 and job2["results"] == job["results"], "the job survives a restart with its results")
    check(d.stop() == 0, "SIGTERM again: exit 0")
    db = sqlite3.connect(DB)
    check(db.execute("PRAGMA integrity_check").fetchone()[0] == "ok", "SQLite integrity_check clean")
    db.execute("UPDATE maps SET data = zeroblob(length(data)) WHERE key = ?", (m1["key"],))
    db.commit()
    db.close()
    d = Daemon()
    st, m5 = d.json("POST", "/api/v1/maps", spec_a)
    check(m5["cache"] == "miss" and m5["traction"] == m1["traction"], "a corrupted row is recomputed, not served")
    check(d.stop() == 0, "SIGTERM: exit 0")

