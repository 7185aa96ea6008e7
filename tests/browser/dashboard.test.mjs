// Browser test of the dashboard: playwright-core driving Debian's chromium (headless,
// --no-sandbox) against a real evtorqued on 127.0.0.1 and a port picked here. Checks that the
// first load draws every chart with data, that the numbers shown equal the API's, that a bad
// field shows the server's error beside it, that exports download files, that the URL keeps
// the spec, the keyboard shortcut, the maps tab and a narrow window. Screenshots go to
// test-artifacts/. Usage: node dashboard.test.mjs EVTORQUED PROJECT_ROOT
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";
import { createRequire } from "node:module";

const [evtorqued, rootArg] = process.argv.slice(2);
const root = path.resolve(rootArg);
const require = createRequire(path.join(root, "package.json"));
const { chromium } = require("playwright-core");
const artifacts = path.join(root, "test-artifacts");
fs.mkdirSync(artifacts, { recursive: true });
let passed = 0, failed = 0;
// Time limits are for a normal build; CMake sets EVTORQUE_TEST_SLOWDOWN=10 under ThreadSanitizer.
const SLOW = Number(process.env.EVTORQUE_TEST_SLOWDOWN || "1");
const check = (cond, what) => { if (cond) passed++; else { failed++; console.log("FAILED:", what); } };
// Every visible chart judged as an engineer reads it: each axis a trace uses has a title, and
// each heatmap or contour's colour scale spans its data. Returns the problems found.
const chartProblems = (page) => page.evaluate(() => {
  const out = [];
  const vis = (el) => !!(el.offsetWidth || el.offsetHeight);
  for (const el of [...document.querySelectorAll(".js-plotly-plot")].filter(vis)) {
    const L = el._fullLayout || {};
    for (const t of el._fullData || []) {
      for (const ax of [t.xaxis && "xaxis" + t.xaxis.slice(1), t.yaxis && "yaxis" + t.yaxis.slice(1)].filter(Boolean))
        if (L[ax] && !((L[ax].title || {}).text || "").trim()) out.push(`${el.id}: ${ax} has no title`);
      if ((t.type === "heatmap" || t.type === "contour") && t.z && typeof t.zmin === "number") {
        const v = t.z.flat().filter((x) => typeof x === "number" && isFinite(x));
        if (v.length && (t.zmin > Math.min(...v) + 1e-9 || t.zmax < Math.max(...v) - 1e-9))
          out.push(`${el.id}: colour scale [${t.zmin}, ${t.zmax}] misses data [${Math.min(...v)}, ${Math.max(...v)}]`);
      }
    }
  }
  return out;
});

const port = await new Promise((ok) => { const s = net.createServer(); s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => ok(p)); }); });
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "evt-dash-"));
const daemon = spawn(evtorqued, ["--bind", "127.0.0.1", "--port", String(port), "--db", path.join(tmp, "db"),
  "--static", path.join(root, "static")], { stdio: ["ignore", "ignore", "ignore"] });
const base = `http://127.0.0.1:${port}`;
for (let i = 0; i < 100 * SLOW; i++) {
  try { if ((await fetch(base + "/api/v1/health")).ok) break; } catch (e) { await new Promise((r) => setTimeout(r, 100)); }
}
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync"] });
try {
  const context = await browser.newContext({ acceptDownloads: true, viewport: { width: 1300, height: 1000 } });
  context.setDefaultTimeout(30000 * SLOW);
  const page = await context.newPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("request", (r) => { if (!r.url().startsWith(base) && !r.url().startsWith("blob:") && !r.url().startsWith("data:")) errors.push("outside request " + r.url()); });
  await page.goto(base + "/");
  await page.waitForSelector("#energy tr[data-strategy='OPT']", { timeout: 60000 * SLOW });
  // every results chart has data
  const counts = await page.evaluate(() => ["plot-losses", "plot-sankey", "plot-speed", "plot-torque", "plot-battery"]
    .map((id) => (document.getElementById(id)._fullData || []).filter((t) => (t.x && t.x.length) || t.type === "sankey").length));
  check(counts.every((n) => n > 0), "every results chart has data: " + counts);
  await page.screenshot({ path: path.join(artifacts, "results.png"), fullPage: true });
  // the numbers shown equal the API's for the same request
  const api = await (await fetch(base + "/api/v1/simulate", { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ preset: "quad-suv", cycle: "wltc_class3b", strategies: ["ED", "SA", "CA", "ICA", "OPT"], options: { traces: true } }) })).json();
  const shown = await page.evaluate(() => Object.fromEntries([...document.querySelectorAll("#energy tr[data-strategy]")]
    .map((tr) => [tr.dataset.strategy, [...tr.querySelectorAll("td")].map((td) => td.textContent)])));
  for (const k of ["ED", "SA", "CA", "ICA", "OPT"]) {
    check(shown[k][1] === api.results[k].battery_energy_wh.toFixed(1), `${k} battery Wh shown ${shown[k][1]} = API ${api.results[k].battery_energy_wh.toFixed(1)}`);
    check(shown[k][2] === api.results[k].consumption_wh_per_km.toFixed(2), `${k} Wh/km shown equals the API's`);
    check(shown[k][6] === api.savings_pct[k].vs_ED.toFixed(2), `${k} saving vs ED shown equals the API's`);
  }
  // the headline: each strategy's saving against ED and SA in Wh/km and %, and the range gained,
  // worked out here from the API's own figures
  const head = await page.evaluate(() => Object.fromEntries([...document.querySelectorAll("#headline .saving")]
    .map((d) => [d.dataset.strategy, d.textContent])));
  for (const k of ["SA", "CA", "ICA", "OPT"]) {
    const r = api.results[k], ed = api.results.ED, sa = api.results.SA;
    const whkm = ed.consumption_wh_per_km - r.consumption_wh_per_km, pct = 100 * whkm / ed.consumption_wh_per_km;
    const fmt = (x, d) => (x >= 0 ? "" : "−") + Math.abs(x).toFixed(d);
    const text = head[k] || "";
    check(text.includes(`${fmt(whkm, 2)} Wh/km (${fmt(pct, 1)} %) against ED`), `${k} headline vs ED: ${text}`);
    if (k !== "SA") {
      const s2 = sa.consumption_wh_per_km - r.consumption_wh_per_km;
      check(text.includes(`${fmt(s2, 2)} Wh/km (${fmt(100 * s2 / sa.consumption_wh_per_km, 1)} %) against SA`), `${k} headline vs SA: ${text}`);
    }
    const dr = r.range_km - ed.range_km;
    check(text.includes(`range ${dr >= 0 ? "+" : "−"}${Math.abs(dr).toFixed(1)} km`), `${k} headline range gained: ${text}`);
  }
  check(Object.keys(head)[0] === Object.entries(api.results).filter(([k]) => k !== "ED")
    .sort((a, b) => a[1].consumption_wh_per_km - b[1].consumption_wh_per_km)[0][0], "the best strategy heads the headline");
  // the torque chart: each axle's torque stacked and a smoothed front share, not the raw ratio
  const torque = await page.evaluate(() => document.getElementById("plot-torque")._fullData.map((t) => [t.name, t.stackgroup || "", t.yaxis]));
  check(torque.filter((t) => t[1] === "wheel").length === 2 && torque.some((t) => t[2] === "y2" && t[0].includes("mean")),
    "torque chart: axles stacked, the split as a rolling mean: " + JSON.stringify(torque));
  check(await page.inputValue("#preset") === "quad-suv", "the Preset box names the preset of an unchanged spec");
  const resultsProblems = await chartProblems(page);
  check(resultsProblems.length === 0, "results charts: every axis titled, colour scales span their data: " + resultsProblems.join("; "));
  // exports download files
  const [dl] = await Promise.all([page.waitForEvent("download"), page.click("#export-json")]);
  const file = path.join(artifacts, "export.json");
  await dl.saveAs(file);
  check(JSON.parse(fs.readFileSync(file, "utf8")).results.OPT.battery_energy_wh === api.results.OPT.battery_energy_wh, "JSON export is the result");
  const [dl2] = await Promise.all([page.waitForEvent("download"), page.click("#export-csv")]);
  await dl2.saveAs(path.join(artifacts, "export.csv"));
  check(fs.readFileSync(path.join(artifacts, "export.csv"), "utf8").startsWith("strategy,battery_energy_wh"), "CSV export");
  const [dl3] = await Promise.all([page.waitForEvent("download"), page.click("#export-png")]);
  await dl3.saveAs(path.join(artifacts, "losses.png"));
  check(fs.readFileSync(path.join(artifacts, "losses.png")).subarray(1, 4).toString() === "PNG", "PNG export");
  // a bad field shows the server's error beside it
  await page.fill("input[data-path='/vehicle/mass_kg']", "-5");
  await page.dispatchEvent("input[data-path='/vehicle/mass_kg']", "change");
  check(await page.inputValue("#preset") === "" && (await page.textContent("#preset option:checked")) === "custom",
    "the Preset box says custom once a field is changed");
  await page.click("#run");
  await page.waitForFunction(() => document.querySelector(".field-error[data-for='/vehicle/mass_kg']").textContent.length > 0);
  const msg = await page.textContent(".field-error[data-for='/vehicle/mass_kg']");
  check(msg.includes("/vehicle/mass_kg") && msg.includes("-5"), "the server's error beside the mass field: " + msg);
  check(await page.isVisible("#error"), "the error box is shown");
  await page.screenshot({ path: path.join(artifacts, "field-error.png") });
  // the forward model: the cycle drawn against the vehicle, with the tracking error
  await page.check("#forward");
  await page.fill("input[data-path='/vehicle/mass_kg']", "2250");
  await page.dispatchEvent("input[data-path='/vehicle/mass_kg']", "change");
  await page.click("#run");
  await page.waitForFunction(() => (document.getElementById("plot-speed")._fullData || []).length === 2, null, { timeout: 60000 * SLOW });
  check((await page.evaluate(() => document.getElementById("plot-speed").layout.title.text)).includes("tracking error"), "forward model shows its tracking error");
  await page.uncheck("#forward");
  // the URL keeps the spec; a reload restores it
  await page.fill("input[data-path='/vehicle/mass_kg']", "2400");
  await page.dispatchEvent("input[data-path='/vehicle/mass_kg']", "change");
  await page.keyboard.press("Control+Enter");
  await page.waitForFunction(() => document.getElementById("status").textContent.startsWith("done"));
  const url = page.url();
  check(url.includes("#spec="), "the URL carries the spec");
  const page2 = await context.newPage();
  await page2.goto(url);
  await page2.waitForSelector("#energy tr[data-strategy='OPT']", { timeout: 60000 * SLOW });
  check(await page2.inputValue("input[data-path='/vehicle/mass_kg']") === "2400", "a shared link restores the spec");
  const mass = await page2.evaluate(() => document.querySelector("#energy tr[data-strategy='ED'] td:nth-child(2)").textContent);
  check(Number(mass) > Number(shown.ED[1]), "a heavier car uses more energy (" + mass + " > " + shown.ED[1] + ")");
  // the maps tab: the I-CA heatmap with tau_sw, the efficiency map with operating points, idle loss
  await page2.click("[data-tab=maps]");
  await page2.waitForFunction(() => ["plot-map", "plot-efficiency", "plot-idle"].every((id) => (document.getElementById(id)._fullData || []).length > 0), null, { timeout: 60000 * SLOW });
  const mapTraces = await page2.evaluate(() => document.getElementById("plot-map")._fullData.map((t) => t.type));
  check(mapTraces.includes("heatmap") && mapTraces.includes("scatter"), "map heatmap with the switching torque");
  await page2.waitForFunction(() => (document.getElementById("plot-efficiency")._fullData || []).some((t) => t.type === "scatter" && t.mode === "markers"), null, { timeout: 60000 * SLOW });
  const motorMap = await page2.evaluate(() => { const el = document.getElementById("plot-efficiency");
    return { types: el._fullData.map((t) => t.type), x: el.layout.xaxis.title.text, y: el.layout.yaxis.title.text,
      nx: el._fullData[0].x.length, ny: el._fullData[0].y.length, pts: el._fullData.filter((t) => t.mode === "markers").map((t) => t.x.length)[0] || 0,
      title: el.layout.title.text }; });
  check(motorMap.types.filter((t) => t === "contour").length >= 1 && motorMap.x.includes("rpm") && motorMap.y.includes("N m")
    && motorMap.nx >= 60 && motorMap.ny >= 60 && motorMap.pts >= 10 && motorMap.title.includes("OPT"),
    "the motor's map: contours over rpm x N m from a >= 60 x 60 grid, the envelope and OPT's operating points: " + JSON.stringify(motorMap));
  await page2.selectOption("#points-of", "ED");
  await page2.waitForFunction(() => document.getElementById("plot-efficiency").layout.title.text.includes("of ED"));
  check(true, "operating points of the chosen strategy");
  await page2.selectOption("#level", "wheel");
  await page2.selectOption("#component", "motor");
  await page2.waitForFunction(() => document.getElementById("plot-efficiency").layout.title.text.startsWith("Efficiency (motor)"));
  check(true, "per-component efficiency map at the wheel");
  await page2.selectOption("#level", "motor");
  await page2.waitForFunction(() => document.getElementById("plot-efficiency").layout.title.text.includes("motor efficiency"));
  const mapsProblems = await chartProblems(page2);
  check(mapsProblems.length === 0, "maps charts: every axis titled, colour scales span their data: " + mapsProblems.join("; "));
  const icaRange = await page2.evaluate(() => { const t = document.getElementById("plot-map")._fullData[0]; return [t.zmin, t.zmax]; });
  check(icaRange[0] === 0 && icaRange[1] === 1, "the I-CA map's colour scale is r* from 0 to 1: " + icaRange);
  await page2.screenshot({ path: path.join(artifacts, "maps.png"), fullPage: true });
  check(page2.url().includes("#tab=maps&spec="), "the URL names the open tab");
  // a link to the maps tab of a car with two different drivetrains: one efficiency map each
  const two = Buffer.from(JSON.stringify({ preset: "model3-awd", cycle: "udds" })).toString("base64");
  const page3 = await context.newPage();
  await page3.goto(`${base}/#tab=maps&spec=${two}`);
  await page3.waitForFunction(() => ["plot-efficiency", "plot-efficiency-2"].every((id) =>
    ((document.getElementById(id) || {})._fullData || []).some((t) => t.type === "scatter")), null, { timeout: 60000 * SLOW });
  const titles = await page3.evaluate(() => ["plot-efficiency", "plot-efficiency-2"].map((id) => document.getElementById(id).layout.title.text));
  check(!(await page3.evaluate(() => document.getElementById("tab-maps").hidden)) && titles[0].includes("front") && titles[1].includes("rear"),
    "#tab=maps opens the maps tab; front and rear each have their efficiency map: " + titles);
  await page3.close();
  // sizing through the daemon, and a job with progress
  await page2.click("[data-tab=sizing]");
  await page2.click("#size");
  await page2.waitForSelector("#size-table tr:nth-child(2)", { timeout: 60000 * SLOW });
  check((await page2.textContent("#size-table")).includes("binding"), "sizing result shown");
  await page2.click("#sweep");
  await page2.waitForFunction(() => document.getElementById("job-status").textContent.includes("done"), null, { timeout: 120000 * SLOW });
  check(await page2.evaluate(() => (document.getElementById("plot-jobs")._fullData || []).length === 1), "job results plotted");
  await page2.click("#pareto");
  await page2.waitForFunction(() => (document.getElementById("plot-pareto")._fullData || []).length === 2, null, { timeout: 120000 * SLOW });
  const front = await page2.evaluate(() => document.getElementById("plot-pareto")._fullData[1].x.length);
  check(front >= 1, "the sweep's Pareto front is drawn (" + front + " points)");
  await page2.screenshot({ path: path.join(artifacts, "sizing.png"), fullPage: true });
  // compare two specs
  await page2.click("[data-tab=compare]");
  await page2.click("#compare");
  await page2.waitForFunction(() => (document.getElementById("plot-compare")._fullData || []).length === 2, null, { timeout: 60000 * SLOW });
  // Compare runs spec A as Results does: the same numbers in both tabs
  const inResults = await page2.evaluate(() => Object.fromEntries([...document.querySelectorAll("#energy tr[data-strategy]")]
    .map((tr) => [tr.dataset.strategy, tr.querySelectorAll("td")[2].textContent])));
  const inCompare = await page2.evaluate(() => Object.fromEntries([...document.querySelectorAll("#compare-table tr")].slice(1)
    .map((tr) => [tr.cells[0].textContent, tr.cells[1].textContent])));
  check(Object.keys(inCompare).length >= 1 && Object.entries(inCompare).every(([k, v]) => inResults[k] === v),
    "Compare shows spec A's Wh/km as Results does: " + JSON.stringify(inCompare) + " vs " + JSON.stringify(inResults));
  const compareProblems = await chartProblems(page2);
  check(compareProblems.length === 0, "compare chart axes titled: " + compareProblems.join("; "));
  // a narrow window: no sideways scrolling
  await page2.setViewportSize({ width: 400, height: 900 });
  await page2.click("[data-tab=results]");
  await page2.waitForTimeout(500);
  const overflow = await page2.evaluate(() => document.documentElement.scrollWidth);
  check(overflow <= 420, "narrow window fits (scroll width " + overflow + ")");
  await page2.screenshot({ path: path.join(artifacts, "narrow.png"), fullPage: true });
  check(errors.length === 0, "no page errors or outside requests: " + errors.join("; "));
  // visible failures: a daemon that stops answering, and a missing Plotly file, are said in the page
  const page4 = await context.newPage();
  await page4.goto(base + "/");
  await page4.waitForSelector("#energy tr[data-strategy='OPT']", { timeout: 60000 * SLOW });
  await page4.route("**/api/v1/simulate", (route) => route.abort("connectionrefused"));
  await page4.click("#run");
  await page4.waitForFunction(() => document.getElementById("status").textContent.startsWith("error"), null, { timeout: 30000 * SLOW });
  check((await page4.textContent("#error")).includes("does not answer"), "an unreachable daemon is said in the page: " + await page4.textContent("#error"));
  await page4.close();
  const page5 = await context.newPage();
  await page5.route("**/vendor/plotly.min.js", (route) => route.fulfill({ status: 404, body: "" }));
  await page5.goto(base + "/");
  await page5.waitForFunction(() => !document.getElementById("error").hidden, null, { timeout: 30000 * SLOW });
  await page5.waitForSelector("#energy tr[data-strategy='OPT']", { timeout: 60000 * SLOW });
  check(!(await page5.evaluate(() => document.getElementById("error").hidden)) && (await page5.textContent("#error")).includes("plotly.min.js"),
    "a missing Plotly file is said in the page, and stays said after a run: " + await page5.textContent("#error"));
  await page5.screenshot({ path: path.join(artifacts, "no-plotly.png") });
  await page5.close();
} finally {
  await browser.close();
  daemon.kill("SIGTERM");
  await new Promise((resolve) => (daemon.exitCode !== null ? resolve() : daemon.once("exit", resolve)));
  fs.rmSync(tmp, { recursive: true, force: true }); /* its database, nothing left behind */
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
