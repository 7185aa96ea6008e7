-- wrk script for tools/soak.sh: a mixed workload (simulate, maps, losses, performance, a small
-- job now and then), counting answers by status class in globals the summary reads.
local reqs = {
  {"/api/v1/simulate", '{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED", "ICA"]}'},
  {"/api/v1/maps", '{"preset": "model3-awd"}'},
  {"/api/v1/losses", '{"preset": "quad-suv"}'},
  {"/api/v1/performance", '{"preset": "quad-suv"}'},
  {"/api/v1/simulate", '{"preset": "model3-awd", "cycle": "udds", "strategies": ["SA", "CA"]}'},
  {"/api/v1/maps", '{"preset": "quad-suv"}'},
  {"/api/v1/losses", '{"preset": "model3-awd"}'},
  {"/api/v1/simulate", '{"preset": "quad-suv", "cycle": "hwfet", "strategies": ["ED"]}'},
}
local job = '{"specs": [{"preset": "quad-suv", "cycle": "sc03", "strategies": ["ED"]}]}'
local n = 0
ok, client, unavailable, server = 0, 0, 0, 0

function request()
  n = n + 1
  local hdr = {["Content-Type"] = "application/json"}
  if n % 200 == 0 then
    return wrk.format("POST", "/api/v1/jobs", hdr, job)
  end
  local r = reqs[n % #reqs + 1]
  return wrk.format("POST", r[1], hdr, r[2])
end

function response(status)
  if status < 400 then ok = ok + 1
  elseif status < 500 then client = client + 1
  elseif status == 503 then unavailable = unavailable + 1
  else server = server + 1 end
end

local threads = {}
function setup(t) table.insert(threads, t) end

function done(summary, latency)
  local o, c, u, s = 0, 0, 0, 0
  for _, t in ipairs(threads) do
    o = o + t:get("ok"); c = c + t:get("client"); u = u + t:get("unavailable"); s = s + t:get("server")
  end
  io.write(string.format("answers: %d ok, %d 4xx, %d 503, %d other 5xx; p50 %.1f ms, p99 %.1f ms, max %.1f ms\n",
    o, c, u, s, latency:percentile(50) / 1e3, latency:percentile(99) / 1e3, latency.max / 1e3))
end
