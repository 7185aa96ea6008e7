#!/usr/bin/env python3
"""Packaging and scale-out (no Docker engine runs here): the Dockerfile, compose file and
Kubernetes manifests parse and say what CI does; two daemons behind Debian's nginx, using
docker/nginx.conf, serve a batch of requests spread over both with results identical to one
daemon's. Run by pytest (ctest): EVTORQUED and EVTORQUE_ROOT in the environment."""
import http.client, json, os, re, shutil, signal, socket, subprocess, sys, tempfile, time

from harness import check, free_port
import yaml  # Debian's python3-yaml, for /usr/bin/python3 that runs the tests (tools/deps.sh)

EVD, ROOT = os.environ["EVTORQUED"], os.environ["EVTORQUE_ROOT"]


# the Dockerfile: known instructions, two stages, the build runs what CI runs
def test_dockerfile():
    INSTR = {"FROM", "RUN", "COPY", "WORKDIR", "USER", "EXPOSE", "HEALTHCHECK", "ENTRYPOINT", "CMD",
             "ENV", "ARG", "LABEL", "VOLUME"}
    with open(os.path.join(ROOT, "docker", "Dockerfile")) as f:
        text = re.sub(r"\\\n", " ", f.read())
    lines = [l.strip() for l in text.splitlines() if l.strip() and not l.strip().startswith("#")]
    words = [l.split()[0] for l in lines]
    check(all(w in INSTR for w in words), "Dockerfile instructions are known: %s" % sorted(set(words) - INSTR))
    froms = [l for l in lines if l.startswith("FROM")]
    check(len(froms) == 2 and "debian:bookworm" in froms[0] and " AS build" in froms[0], "multi-stage on Debian 12")
    check(any("tools/deps.sh" in l and "make build" in l for l in lines if l.startswith("RUN")),
          "the build stage runs tools/deps.sh and make build, as CI's make test does")
    user = [l for l in lines if l.startswith("USER")]
    check(user and user[-1].split()[1] not in ("root", "0"), "runs as a non-root user")
    check(any(l.startswith("HEALTHCHECK") and "/api/v1/health" in l for l in lines), "healthcheck on /api/v1/health")
    entry = json.loads(next(l for l in lines if l.startswith("ENTRYPOINT"))[len("ENTRYPOINT"):])
    check(entry[0] == "evtorqued" and "--allow-remote" in entry and "--db" in entry, "entrypoint starts the daemon")
    with open(os.path.join(ROOT, ".ci", "run")) as f:
        check("make test" in f.read(), "CI runs make test, whose build step the Dockerfile runs")
    with open(os.path.join(ROOT, ".dockerignore")) as f:
        ignored = [l.strip() for l in f if l.strip() and not l.startswith("#")]
    check("build/" in ignored and "build-*/" in ignored and "node_modules/" in ignored,
          "the image's context leaves out local build directories (another checkout's CMake cache)")


# compose and Kubernetes manifests
def test_compose_and_kubernetes():
    with open(os.path.join(ROOT, "docker", "compose.yaml")) as f:
        comp = yaml.safe_load(f)
    svc = comp["services"]["evtorqued"]
    check(svc["build"]["dockerfile"] == "docker/Dockerfile" and any("/var/lib/evtorque" in v for v in svc["volumes"]),
          "compose: the daemon with a volume for its database")
    kinds = {}
    for name in ("deployment.yaml", "service.yaml", "batch-job.yaml"):
        with open(os.path.join(ROOT, "docker", "k8s", name)) as f:
            doc = yaml.safe_load(f)
        kinds[doc["kind"]] = doc
    check(set(kinds) == {"Deployment", "Service", "Job"}, "Deployment, Service and Job manifests")
    job = kinds["Job"]["spec"]
    check(job["completionMode"] == "Indexed" and "--shard ${JOB_COMPLETION_INDEX}/4" in job["template"]["spec"]["containers"][0]["command"][2]
          and job["completions"] == 4, "an Indexed Job shards evtorque batch")
    check(kinds["Deployment"]["spec"]["template"]["spec"]["containers"][0]["readinessProbe"]["httpGet"]["path"] == "/api/v1/health",
          "readiness on /api/v1/health")


# scale-out: two daemons behind nginx
def test_two_daemons_behind_nginx():
    nginx = shutil.which("nginx") or "/usr/sbin/nginx"


    def post(port, path, body):
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        c.request("POST", path, body=json.dumps(body), headers={"Content-Type": "application/json"})
        r = c.getresponse()
        data = json.loads(r.read())
        c.close()
        return r.status, data


    def wait(port):
        for _ in range(200):
            try:
                c = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
                c.request("GET", "/api/v1/health")
                if c.getresponse().status == 200:
                    return True
            except OSError:
                time.sleep(0.05)
        return False


    tmp = tempfile.mkdtemp()
    ports = [free_port(), free_port()]
    logs = [os.path.join(tmp, "d%d.log" % i) for i in range(2)]
    daemons = [subprocess.Popen([EVD, "--port", str(p), "--db", os.path.join(tmp, "db%d" % i)],
                                stdout=subprocess.DEVNULL, stderr=open(logs[i], "w")) for i, p in enumerate(ports)]
    front = free_port()
    with open(os.path.join(ROOT, "docker", "nginx.conf")) as f:
        conf = f.read().replace("127.0.0.1:8081", "127.0.0.1:%d" % ports[0]).replace(
            "127.0.0.1:8082", "127.0.0.1:%d" % ports[1]).replace("listen 127.0.0.1:8080", "listen 127.0.0.1:%d" % front)
    with open(os.path.join(tmp, "nginx.conf"), "w") as f:
        f.write(conf)
    ng = subprocess.Popen([nginx, "-p", tmp, "-c", os.path.join(tmp, "nginx.conf"), "-g", "daemon off;"],
                          stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp, "nginx.log"), "w"))
    try:
        check(all(wait(p) for p in ports) and wait(front), "two daemons and nginx up")
        specs = [{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED", "SA"], "vehicle": {"mass_kg": 2000 + 25 * i}}
                 for i in range(20)]
        through = [post(front, "/api/v1/simulate", s) for s in specs]
        check(all(st == 200 for st, _ in through), "20 requests answered through nginx")
        for _ in range(50):  # a daemon logs a request once it has been answered: give it a moment
            served = []
            for lg in logs:
                with open(lg) as f:
                    served.append(sum(1 for l in f if l.startswith("POST /api/v1/simulate")))
            if sum(served) >= 20:
                break
            time.sleep(0.1)
        check(all(n > 0 for n in served) and sum(served) == 20, "the batch was spread over both daemons %s" % served)
        direct = [post(ports[0], "/api/v1/simulate", s)[1] for s in specs]
        for a, b in zip(through, direct):
            a[1]["maps"].pop("cache", None)
            b["maps"].pop("cache", None)
        check(all(json.dumps(a[1], sort_keys=True) == json.dumps(b, sort_keys=True) for a, b in zip(through, direct)),
              "results identical to one daemon's")
    finally:
        ng.send_signal(signal.SIGQUIT)
        ng.wait(timeout=10)
        for d in daemons:
            d.send_signal(signal.SIGTERM)
            d.wait(timeout=20)
        shutil.rmtree(tmp, ignore_errors=True)

