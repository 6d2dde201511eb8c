// gpcdrive app: controls -> /api/views -> all views, on every change.
// One request at a time; changes made while a request is in flight are coalesced into the
// next one. Latency (control change -> every view redrawn) is measured with performance.now()
// and kept in window.gpcApp.latencies (the benchmark reads it).
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const C = { ref: "#7d8a97", drive: "#1f5fa8", load: "#d9822b", torque: "#6a3d9a",
    current: "#1b7a3d", limit: "#b3261e", pi: "#c2185b", SG: "#1f5fa8", Sun: "#d9822b",
    Syn: "#1b7a3d" };

  const app = {
    controls: [],        // control specs from /api/schema
    base: {},            // key -> base text
    extra: {},           // overrides applied by "tune" that have no control (e.g. gpc.scaling)
    latencies: [],       // [{ms, frame_ms, server_ms, fetch_ms, draw_ms}]
    renders: 0,
    last: null,          // last views object
    inflight: false, pending: false, dirtySince: null,
  };
  window.gpcApp = app;

  // ---- value formatting ---------------------------------------------------------------
  function fmtNum(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) return "–";
    return Number(v).toPrecision(digits || 4).replace(/(\.\d*?)0+(e|$)/, "$1$2")
      .replace(/\.(e|$)/, "$1");
  }
  function pct(x) { return x === null || x === undefined ? "–" : x.toFixed(2) + " %"; }
  function toText(v, kind) {
    if (v === null || v === undefined) return "";
    if (Array.isArray(v)) return JSON.stringify(v);
    if (kind === "float" || kind === "floats") {
      return Number.isInteger(v) ? v.toFixed(1) : String(v);
    }
    return String(v);
  }
  function sliderToValue(spec, pos) {
    const s = spec.slider, u = pos / 1000;
    let v = s.scale === "log" ? Math.pow(10, Math.log10(s.lo) + u * (Math.log10(s.hi) -
      Math.log10(s.lo))) : s.lo + u * (s.hi - s.lo);
    if (spec.kind === "int") return String(Math.round(v));
    v = Number(v.toPrecision(3));
    return Number.isInteger(v) ? v.toFixed(1) : String(v);
  }
  function valueToSlider(spec, text) {
    const s = spec.slider, v = parseFloat(text);
    if (!isFinite(v)) return null;
    let u = s.scale === "log" ? (Math.log10(Math.max(v, s.lo)) - Math.log10(s.lo)) /
      (Math.log10(s.hi) - Math.log10(s.lo)) : (v - s.lo) / (s.hi - s.lo);
    return Math.round(Math.max(0, Math.min(1, u)) * 1000);
  }

  // ---- controls -------------------------------------------------------------------------
  const GROUPS = { gpc: "GPC", plant: "Plant", scenario: "Scenario" };

  function buildControls(specs) {
    const root = $("controls");
    const opts = root.querySelector(".display-opts");
    for (const [g, title] of Object.entries(GROUPS)) {
      const h = document.createElement("h2"); h.textContent = title;
      root.insertBefore(h, opts);
      for (const spec of specs.filter((s) => s.group === g)) {
        root.insertBefore(buildControl(spec), opts);
      }
    }
    const h = document.createElement("h2"); h.textContent = "Display";
    root.insertBefore(h, opts);
  }

  function buildControl(spec) {
    const row = document.createElement("div");
    row.className = "ctl"; row.dataset.for = spec.key;
    const lab = document.createElement("label");
    lab.innerHTML = spec.label; lab.title = spec.key + ": " + spec.doc;
    row.appendChild(lab);
    let box;
    if (spec.kind === "str") {
      box = document.createElement("select");
      for (const c of spec.choices) {
        const o = document.createElement("option"); o.value = c; o.textContent = c;
        box.appendChild(o);
      }
    } else {
      box = document.createElement("input");
      const scalar = ["int", "float"].includes(spec.kind) ||
        (spec.kind === "floats" && !Array.isArray(spec.value));
      box.type = "text";
      box.inputMode = scalar ? "decimal" : "text";
      box.spellcheck = false;
      if (spec.optional) box.placeholder = "default";
    }
    box.className = "box"; box.dataset.key = spec.key; box.id = "ctl-" + spec.key;
    box.title = spec.key + " — allowed " + spec.allowed;
    lab.htmlFor = box.id;
    spec.text = toText(spec.value, spec.kind);
    box.value = spec.text;
    app.base[spec.key] = spec.text;
    let slider = null;
    if (spec.slider) {
      slider = document.createElement("input");
      slider.type = "range"; slider.min = 0; slider.max = 1000; slider.step = 1;
      slider.dataset.sliderFor = spec.key;
      slider.setAttribute("aria-label", spec.key + " slider");
      const p = valueToSlider(spec, spec.text); if (p !== null) slider.value = p;
      slider.addEventListener("input", () => {
        box.value = sliderToValue(spec, Number(slider.value));
        changed();
      });
      row.appendChild(slider);
    } else {
      row.classList.add("wide");
    }
    row.appendChild(box);
    box.addEventListener(spec.kind === "str" ? "change" : "input", () => {
      if (slider) { const p = valueToSlider(spec, box.value); if (p !== null) slider.value = p; }
      changed();
    });
    const unit = document.createElement("div"); unit.className = "unit";
    unit.textContent = spec.allowed + " · " + spec.doc;
    unit.title = spec.doc;
    row.appendChild(unit);
    spec.box = box; spec.sliderEl = slider; spec.row = row;
    return row;
  }

  function overrides() {
    const q = new URLSearchParams();
    for (const spec of app.controls) {
      const t = spec.box.value.trim();
      spec.row.classList.toggle("changed", t !== app.base[spec.key]);
      if (t !== app.base[spec.key] && t !== "") q.append(spec.key, t);
    }
    for (const [k, v] of Object.entries(app.extra)) q.append(k, v);
    return q;
  }

  function setControl(key, value) {
    const spec = app.controls.find((s) => s.key === key);
    if (!spec) return false;
    spec.box.value = toText(value, spec.kind);
    if (spec.sliderEl) {
      const p = valueToSlider(spec, spec.box.value); if (p !== null) spec.sliderEl.value = p;
    }
    return true;
  }

  // ---- update loop ----------------------------------------------------------------------
  function changed() {
    if (app.dirtySince === null) app.dirtySince = performance.now();
    if (app.inflight) { app.pending = true; return; }
    request();
  }

  function status(text, state) {
    const s = $("status"); s.textContent = text; s.dataset.state = state || "ok";
  }

  async function request() {
    const since = app.dirtySince === null ? performance.now() : app.dirtySince;
    app.dirtySince = null; app.pending = false; app.inflight = true;
    const q = overrides();
    if ($("opt-pi").checked) q.append("app.pi", "1");
    status("updating…", "busy");
    const t0 = performance.now();
    try {
      const r = await fetch("/api/views?" + q.toString());
      if (!r.ok) {
        const msg = (await r.text()).trim();
        showError(msg);
      } else {
        const v = await r.json();
        const t1 = performance.now();
        render(v);
        const t2 = performance.now();
        app.renders += 1;
        app.drawnAt = t2;
        document.body.dataset.renders = String(app.renders);
        const rec = { ms: t2 - since, server_ms: v.server_ms, fetch_ms: t1 - t0,
          draw_ms: t2 - t1, frame_ms: null };
        app.latencies.push(rec);
        requestAnimationFrame(() => { rec.frame_ms = performance.now() - since; });
        status("views updated in " + rec.ms.toFixed(0) + " ms (server " +
          v.server_ms.toFixed(0) + " ms, draw " + rec.draw_ms.toFixed(0) + " ms)", "ok");
      }
    } catch (e) {
      showError("error: " + e);
    } finally {
      app.inflight = false;
      if (app.pending) request();
    }
  }

  function showError(msg) {
    status(msg, "error");
    const m = $("message"); m.hidden = false; m.className = "message"; m.textContent = msg;
    for (const spec of app.controls) {
      spec.row.classList.toggle("invalid", msg.includes(spec.key + " ") ||
        msg.includes(spec.key + ","));
    }
  }

  // ---- rendering --------------------------------------------------------------------------
  function f32(b64) {
    const bin = atob(b64), n = bin.length, bytes = new Uint8Array(n);
    for (let i = 0; i < n; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  function times(s) {
    const t = new Float32Array(s.n);
    for (let k = 0; k < s.n; k++) t[k] = s.t0 + k * s.Ts;
    return t;
  }

  let charts = null;
  function makeCharts() {
    const Ch = window.GpcPlot.Chart;
    charts = {
      speed: new Ch($("plot-speed"), { ylabel: "speed [rad/s]", xname: "t [s]" }),
      torque: new Ch($("plot-torque"), { ylabel: "M_shaft [Nm]", xname: "t [s]" }),
      current: new Ch($("plot-current"), { ylabel: "i_sq* [A]", xlabel: "t [s]",
        xname: "t [s]" }),
      poles: new Ch($("plot-poles"), { equal: true, xlabel: "Re z", ylabel: "Im z" }),
      bode: new Ch($("plot-bode"), { xlog: true, xlabel: "f [Hz]", ylabel: "|S| [dB]",
        xname: "f [Hz]" }),
    };
  }

  function setFig(id, text, cls) {
    const el = $(id); el.textContent = text;
    const card = el.closest(".fig");
    card.classList.remove("bad", "good"); if (cls) card.classList.add(cls);
  }

  function render(v) {
    app.last = v;
    const m = $("message");
    if (v.warnings && v.warnings.length) {
      m.hidden = false; m.className = "message warn"; m.textContent = "warning: " +
        v.warnings.join(" | ");
    } else { m.hidden = true; }
    for (const spec of app.controls) spec.row.classList.remove("invalid");
    const f = v.figures;
    setFig("f-maxz", f.max_pole_magnitude.toFixed(6), f.stable ? "good" : "bad");
    $("f-stable").textContent = f.stable ? "stable (nominal plant)" : "UNSTABLE (nominal plant)";
    $("k-maxz-set").innerHTML = "max |z|, J<sub>load</sub> ×" + fmtNum(f.ratio_min, 3) + "…" +
      fmtNum(f.ratio_max, 3);
    setFig("f-maxz-set", f.max_pole_magnitude_over_set === null ? "–" :
      f.max_pole_magnitude_over_set.toFixed(6), f.stable_over_set ? "good" : "bad");
    $("f-stable-set").textContent = f.stable_over_set ? "stable over the set" :
      "unstable somewhere in the set";
    setFig("f-zeta", f.min_damping_over_set === null ? "–" : f.min_damping_over_set.toFixed(4),
      f.min_damping_over_set !== null && f.min_damping_over_set <= 0 ? "bad" : null);
    setFig("f-os", pct(f.overshoot_pct));
    setFig("f-ts", f.settling_time_s === null ? "not settled" :
      fmtNum(f.settling_time_s * 1e3, 4) + " ms", f.settling_time_s === null ? "bad" : null);
    setFig("f-ms", f.peak_shaft_torque_Nm === null ? "–" : fmtNum(f.peak_shaft_torque_Nm, 4) +
      " Nm");
    setFig("f-iq", f.peak_current_A === null ? "–" : fmtNum(f.peak_current_A, 4) + " A");
    $("f-run").textContent = f.run_stable ? "run: stable" : "run: NOT stable";
    const pi = f.pi;
    $("f-os-pi").textContent = pi ? "PI: " + pct(pi.overshoot_pct) : "";
    $("f-ts-pi").textContent = pi ? "PI: " + (pi.settling_time_s === null ? "not settled" :
      fmtNum(pi.settling_time_s * 1e3, 4) + " ms") : "";
    $("f-ms-pi").textContent = pi ? "PI: " + fmtNum(pi.peak_shaft_torque_Nm, 4) + " Nm" : "";

    // step response
    const s = v.step, t = times(s);
    const sp = [
      { x: t, y: f32(s.w_ref), color: C.ref, dash: [5, 3], width: 1.2, label: "ω_ref" },
      { x: t, y: f32(s.w_drive), color: C.drive, label: "ω_drive (motor)" },
      { x: t, y: f32(s.w_load), color: C.load, label: "ω_load" },
    ];
    const tq = [{ x: t, y: f32(s.M_shaft), color: C.torque, label: "M_shaft GPC" }];
    const cu = [{ x: t, y: f32(s.i_sq_ref), color: C.current, label: "i_sq* GPC" }];
    if (s.pi) {
      const tp = times(s.pi);
      sp.push({ x: tp, y: f32(s.pi.w_drive), color: C.pi, dash: [2, 2], width: 1.3,
        label: "ω_drive PI" });
      tq.push({ x: tp, y: f32(s.pi.M_shaft), color: C.pi, dash: [2, 2], width: 1.3,
        label: "M_shaft PI" });
      cu.push({ x: tp, y: f32(s.pi.i_sq_ref), color: C.pi, dash: [2, 2], width: 1.3,
        label: "i_sq* PI" });
    }
    const xl = [t[0], t[t.length - 1]];
    charts.speed.setData(sp, { xlim: xl });
    charts.torque.setData(tq, { xlim: xl });
    charts.current.setData(cu, { xlim: xl, hlines: [
      { y: s.i_max, color: C.limit, label: "+i_max" },
      { y: -s.i_max, color: C.limit, label: "−i_max" }] });
    $("step-note").textContent = "[sim] scenario, " + fmtNum(f.t_end_s, 3) + " s, " +
      t.length + " samples at fs; J_load ratio " + fmtNum(v.poles.sim_ratio, 3);

    // pole map
    const P = v.poles, bx = [], by = [], cols = [], nb = P.band.length;
    P.band.forEach((set, k) => {
      const u = nb > 1 ? k / (nb - 1) : 0.5;
      const col = "rgb(" + Math.round(40 + 200 * u) + "," + Math.round(110 - 40 * u) + "," +
        Math.round(220 - 180 * u) + ")";
      for (const [re, im] of set) { bx.push(re); by.push(im); cols.push(col); }
    });
    const nx = P.nominal.map((p) => p[0]), ny = P.nominal.map((p) => p[1]);
    const series = [
      { x: bx, y: by, marker: "dot", size: 2, colors: cols, color: "#6b8fd6",
        legendColor: "#8a6ab0",
        label: "J_load ×" + fmtNum(P.ratios[0], 3) + " (blue) … ×" +
          fmtNum(P.ratios[nb - 1], 3) + " (red)" },
      { x: nx, y: ny, marker: "x", size: 4, color: "#1d2733", width: 1.6,
        label: "nominal design" },
    ];
    if (Math.abs(P.sim_ratio - 1) > 1e-12) {
      series.push({ x: P.sim.map((p) => p[0]), y: P.sim.map((p) => p[1]), marker: "o",
        size: 4, color: C.pi, width: 1.4, label: "simulated ×" + fmtNum(P.sim_ratio, 3) });
    }
    let ex = { circle: true, xlim: [-1.1, 1.1], ylim: [-1.1, 1.1] };
    if ($("opt-zoom").checked) {
      const xs = [], ys = [];
      for (let i = 0; i < bx.length; i++) {
        if (Math.hypot(bx[i], by[i]) > 0.9) { xs.push(bx[i]); ys.push(by[i]); }
      }
      for (let i = 0; i < nx.length; i++) {
        if (Math.hypot(nx[i], ny[i]) > 0.9) { xs.push(nx[i]); ys.push(ny[i]); }
      }
      if (xs.length) {
        const x0 = Math.min(...xs), x1 = Math.max(...xs, 1.0);
        const y0 = Math.min(...ys, 0), y1 = Math.max(...ys, 0);
        const pad = Math.max(x1 - x0, y1 - y0) * 0.15 + 0.005;
        ex = { circle: true, xlim: [x0 - pad, x1 + pad], ylim: [y0 - pad, y1 + pad] };
      }
    }
    charts.poles.setData(series, ex);
    $("pole-note").textContent = "max |z| " + f.max_pole_magnitude.toFixed(6) +
      " nominal; band: " + nb + " J_load ratios (analysis.ratio_*)";

    // Bode
    const B = v.bode, fr = f32(B.f_hz), res = v.design.resonance_hz;
    charts.bode.setData([
      { x: fr, y: f32(B.S_G), color: C.SG, label: "S_G (20)" },
      { x: fr, y: f32(B.S_un), color: C.Sun, label: "S_un (21) [dB A/(rad/s)]" },
      { x: fr, y: f32(B.S_yn), color: C.Syn, label: "S_yn (22)" },
    ], { vlines: [{ x: res, label: "resonance " + fmtNum(res, 4) + " Hz" }] });
    const pk = (n) => B[n + "_peak"].db === null ? "–" : fmtNum(B[n + "_peak"].db, 3) +
      " dB @ " + fmtNum(B[n + "_peak"].hz, 3) + " Hz";
    $("bode-note").textContent = "peaks on the grid: S_G " + pk("S_G") + ", S_un " +
      pk("S_un") + ", S_yn " + pk("S_yn");
  }

  // ---- actions ----------------------------------------------------------------------------
  async function showExport(title, files) {
    const dlg = $("export"), tabs = $("export-tabs");
    $("export-title").textContent = title;
    tabs.innerHTML = "";
    const show = async (f) => {
      for (const b of tabs.children) b.classList.toggle("on", b.textContent === f.name);
      const r = await fetch(f.url);
      $("export-text").textContent = await r.text();
      $("export-download").href = f.url; $("export-download").download = f.name;
      if (!r.ok) $("export-download").removeAttribute("href");
    };
    for (const f of files) {
      const b = document.createElement("button"); b.textContent = f.name;
      b.addEventListener("click", () => show(f)); tabs.appendChild(b);
    }
    await show(files[0]);
    if (!dlg.open) dlg.showModal();
  }

  function exportToml() {
    showExport("Configuration (TOML, for --config)", [
      { name: "gpcdrive.toml", url: "/api/toml?" + overrides().toString() }]);
  }

  function exportC() {
    const q = overrides().toString();
    showExport("Generated C controller (double)", ["gpc.h", "gpc.c"].map((n) => (
      { name: n, url: "/api/codegen?" + q + (q ? "&" : "") + "app.file=" + n })));
  }

  function reset() {
    for (const spec of app.controls) setControl(spec.key, spec.value);
    app.extra = {};
    changed();
  }

  function weights(w) {
    if (!Array.isArray(w)) return fmtNum(w, 5);
    return w.length === 1 ? fmtNum(w[0], 5) : fmtNum(w[0], 3) + " … " +
      fmtNum(w[w.length - 1], 3) + " (" + w.length + " values)";
  }

  function fmtFig(x, d) { return x === null || x === undefined ? "–" : fmtNum(x, d || 4); }

  async function tune() {
    const q = overrides();
    q.append("app.budget", $("tune-budget").value);
    $("btn-tune").disabled = true;
    $("tune-result").innerHTML = "";
    $("tune-bar").style.width = "0";
    const r = await fetch("/api/tune?" + q.toString(), { method: "POST" });
    if (!r.ok) { $("tune-log").textContent = (await r.text()).trim();
      $("btn-tune").disabled = false; return; }
    const { job } = await r.json();
    const poll = async () => {
      const st = await (await fetch("/api/tune/" + job)).json();
      $("tune-bar").style.width = (100 * st.progress).toFixed(0) + "%";
      $("tune-log").textContent = st.state + ", " + st.elapsed_s.toFixed(1) + " s" +
        (st.log.length ? " — " + st.log.join("; ") : "");
      if (st.state === "running") { setTimeout(poll, 300); return; }
      $("btn-tune").disabled = false;
      if (st.state === "done") showTuneResult(st);
      else $("tune-log").textContent = st.error || st.state;
    };
    setTimeout(poll, 200);
  }

  function showTuneResult(st) {
    const r = st.result, s = r.settings;
    const names = { paper_operating_point: "paper op. point", pi_tuned: "PI tuned",
      pi_baseline: "PI baseline" };
    const rows = [["tuned GPC", r]].concat(Object.entries(r.compare).map(
      ([k, x]) => [names[k] || k, x]));
    const head = "<tr><th>design</th><th>max |z| set</th><th>ζ min</th><th>overshoot %</th>" +
      "<th>settling ms</th><th>M_shaft Nm</th><th>S_un dB</th><th>spec</th></tr>";
    const body = rows.map(([n, x]) => "<tr><td>" + n + "</td><td>" +
      fmtFig(x.max_pole_magnitude_over_set, 6) + "</td><td>" + fmtFig(x.min_damping_over_set, 3) +
      "</td><td>" + (x.overshoot_pct === null ? "–" : x.overshoot_pct.toFixed(2)) + "</td><td>" +
      fmtFig(x.settling_time_s === null ? null : x.settling_time_s * 1e3) + "</td><td>" +
      fmtFig(x.peak_shaft_torque_Nm) + "</td><td>" + fmtFig(x.S_un_peak_db, 3) + "</td><td>" +
      (x.verified ? "meets" : "fails") + "</td></tr>").join("");
    const el = $("tune-result");
    el.innerHTML = "<div>" + (r.found ? "Found" : "Nothing met the spec; least violating:") +
      " N<sub>p</sub> = " + s.Np + ", N<sub>u</sub> = " + s.Nu + ", λ = " + weights(s.lam) +
      ", δ = " + weights(s.delta) + ", T = (1 − " + fmtNum(s.tau, 4) + " z<sup>−1</sup>)<sup>" +
      s.T_order + "</sup>" + (s.T && s.T.length > s.T_order + 1 ? " (explicit T of order " +
      (s.T.length - 1) + ")" : "") + " — " + r.candidates_evaluated + " candidates, " +
      r.wall_time_s.toFixed(1) + " s</div><table>" + head + body + "</table>";
    const b = document.createElement("button"); b.className = "apply primary";
    b.textContent = "Apply tuned design"; b.id = "btn-apply-tune";
    b.addEventListener("click", () => {
      // the [gpc] values of tuned_config (gpcdrive tune's tuned.toml) that differ
      for (const [k, v] of Object.entries(st.apply)) {
        if (v === null) continue;
        if (!setControl(k, v)) app.extra[k] = Array.isArray(v) ? JSON.stringify(v) : String(v);
      }
      changed();
    });
    el.appendChild(b);
  }

  // ---- start ------------------------------------------------------------------------------
  async function start() {
    const sc = await (await fetch("/api/schema")).json();
    app.controls = sc.controls;
    $("source").textContent = "· " + sc.source;
    for (const b of sc.budgets) {
      const o = document.createElement("option"); o.value = b;
      o.textContent = b === "quick" ? "quick search" : "[tune] budget"; $("tune-budget").appendChild(o);
    }
    buildControls(sc.controls);
    makeCharts();
    $("opt-pi").addEventListener("change", changed);
    $("opt-zoom").addEventListener("change", () => { if (app.last) render(app.last); });
    $("btn-toml").addEventListener("click", exportToml);
    $("btn-c").addEventListener("click", exportC);
    $("btn-reset").addEventListener("click", reset);
    $("btn-tune").addEventListener("click", tune);
    $("export-close").addEventListener("click", () => $("export").close());
    changed();
  }

  document.addEventListener("DOMContentLoaded", start);
})();
