// gpcdrive app: a small canvas line/scatter chart (linear or log x, optional equal aspect).
// No dependencies; redraws a few thousand points in about a millisecond.
"use strict";

(function () {
  const FONT = '11px system-ui, "DejaVu Sans", sans-serif';
  const INK = "#1d2733", MUTED = "#5d6b7a", GRID = "#e6eaef", FRAME = "#b9c2cc";

  function niceStep(span, n) {
    const raw = span / Math.max(1, n);
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    const m = raw / p;
    return (m < 1.5 ? 1 : m < 3 ? 2 : m < 7 ? 5 : 10) * p;
  }

  function linTicks(lo, hi, n) {
    const step = niceStep(hi - lo, n);
    const out = [];
    if (!isFinite(step) || step <= 0 || (hi - lo) / step > 200) return { ticks: out, step: 1 };
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
      out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    }
    return { ticks: out, step: step };
  }

  function fmtTick(v, step) {
    if (v === 0) return "0";
    const a = Math.abs(v);
    if (a >= 1e4 || a < 1e-3) return v.toExponential(0);
    const d = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return v.toFixed(Math.min(d, 6));
  }

  function fmtLog(v) {
    const e = Math.round(Math.log10(v));
    const x = Math.pow(10, e);
    if (e >= 0 && e <= 4) return String(x);
    if (e < 0 && e >= -3) return x.toFixed(-e);
    return "1e" + e;
  }

  class Chart {
    // opts: {xlabel, ylabel, xlog, equal, legend: true, height}
    constructor(canvas, opts) {
      this.canvas = canvas;
      this.opts = Object.assign({ legend: true }, opts || {});
      this.series = [];
      this.extras = {};
      this.cursor = null;
      const ro = new ResizeObserver(() => this.draw());
      ro.observe(canvas);
      canvas.addEventListener("mousemove", (e) => {
        const r = canvas.getBoundingClientRect();
        this.cursor = [e.clientX - r.left, e.clientY - r.top];
        this.draw();
      });
      canvas.addEventListener("mouseleave", () => { this.cursor = null; this.draw(); });
    }

    // series: [{x, y, color, width, dash, label, marker: "x"|"o"|"dot", size}]
    // extras: {hlines: [{y, color, dash, label}], vlines: [...], circle, xlim, ylim}
    setData(series, extras) {
      this.series = series;
      this.extras = extras || {};
      let n = 0;
      for (const s of series) n += s.y.length;
      this.canvas.dataset.points = String(n);
      this.canvas.dataset.series = String(series.length);
      this.draw();
    }

    _range() {
      const ex = this.extras;
      let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
      for (const s of this.series) {
        if (s.noRange) continue;
        const xs = s.x, ys = s.y;
        for (let i = 0; i < ys.length; i++) {
          const x = xs[i], y = ys[i];
          if (!isFinite(x) || !isFinite(y) || (this.opts.xlog && x <= 0)) continue;
          if (x < x0) x0 = x; if (x > x1) x1 = x;
          if (y < y0) y0 = y; if (y > y1) y1 = y;
        }
      }
      for (const h of ex.hlines || []) { if (h.y < y0) y0 = h.y; if (h.y > y1) y1 = h.y; }
      if (ex.xlim) { x0 = ex.xlim[0]; x1 = ex.xlim[1]; }
      if (ex.ylim) { y0 = ex.ylim[0]; y1 = ex.ylim[1]; }
      if (!isFinite(x0)) { x0 = this.opts.xlog ? 1 : 0; x1 = this.opts.xlog ? 10 : 1; }
      if (!isFinite(y0)) { y0 = -1; y1 = 1; }
      if (x1 - x0 <= 0) {
        if (this.opts.xlog) { x0 /= 2; x1 *= 2; } else { x0 -= 0.5; x1 += 0.5; }
      }
      if (y1 - y0 <= 0) { const d = Math.abs(y0) * 0.05 || 0.5; y0 -= d; y1 += d; }
      if (!ex.ylim) { const pad = (y1 - y0) * 0.06; y0 -= pad; y1 += pad; }
      return [x0, x1, y0, y1];
    }

    draw() {
      const c = this.canvas, dpr = window.devicePixelRatio || 1;
      const W = c.clientWidth, H = c.clientHeight;
      if (!W || !H) return;
      if (c.width !== Math.round(W * dpr) || c.height !== Math.round(H * dpr)) {
        c.width = Math.round(W * dpr); c.height = Math.round(H * dpr);
      }
      const g = c.getContext("2d");
      g.setTransform(dpr, 0, 0, dpr, 0, 0);
      g.clearRect(0, 0, W, H);
      g.font = FONT;
      const hasLegend = this.opts.legend && this.series.some((q) => q.label);
      const L = 52, R = 10, T = hasLegend ? 24 : 8, B = this.opts.xlabel ? 32 : 18;
      const pw = W - L - R, ph = H - T - B;
      let [x0, x1, y0, y1] = this._range();
      const xlog = !!this.opts.xlog;
      if (this.opts.equal) {  // same scale on both axes (pole map)
        const sx = (x1 - x0) / pw, sy = (y1 - y0) / ph, s = Math.max(sx, sy);
        const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
        x0 = cx - s * pw / 2; x1 = cx + s * pw / 2; y0 = cy - s * ph / 2; y1 = cy + s * ph / 2;
      }
      const lx0 = xlog ? Math.log10(x0) : x0, lx1 = xlog ? Math.log10(x1) : x1;
      const X = xlog ? (v) => L + (Math.log10(v) - lx0) / (lx1 - lx0) * pw
                     : (v) => L + (v - x0) / (x1 - x0) * pw;
      const Y = (v) => T + (y1 - v) / (y1 - y0) * ph;
      this.map = { X, Y, L, T, pw, ph };
      // grid and ticks
      g.strokeStyle = GRID; g.lineWidth = 1; g.fillStyle = MUTED;
      g.textAlign = "center"; g.textBaseline = "top";
      if (xlog && isFinite(lx0) && isFinite(lx1) && lx1 - lx0 < 30) {
        for (let e = Math.floor(lx0); e <= Math.floor(lx1); e++) {
          for (let m = 1; m < 10; m++) {
            const v = m * Math.pow(10, e);
            const px = X(v);
            if (px < L - 0.5 || px > L + pw + 0.5) continue;
            g.strokeStyle = m === 1 ? "#d5dbe2" : GRID;
            g.beginPath(); g.moveTo(px, T); g.lineTo(px, T + ph); g.stroke();
            if (m === 1) g.fillText(fmtLog(v), px, T + ph + 4);
          }
        }
      } else if (!xlog) {
        const xt = linTicks(x0, x1, Math.max(2, pw / 80));
        for (const v of xt.ticks) {
          const px = X(v);
          g.beginPath(); g.moveTo(px, T); g.lineTo(px, T + ph); g.stroke();
          g.fillText(fmtTick(v, xt.step), px, T + ph + 4);
        }
      }
      const yt = linTicks(y0, y1, Math.max(2, ph / 40));
      g.textAlign = "right"; g.textBaseline = "middle";
      for (const v of yt.ticks) {
        const py = Y(v);
        g.strokeStyle = v === 0 ? "#c3cbd4" : GRID;
        g.beginPath(); g.moveTo(L, py); g.lineTo(L + pw, py); g.stroke();
        g.fillText(fmtTick(v, yt.step), L - 5, py);
      }
      // labels
      g.fillStyle = INK;
      if (this.opts.xlabel) { g.textAlign = "center"; g.textBaseline = "bottom";
        g.fillText(this.opts.xlabel, L + pw / 2, H - 1); }
      if (this.opts.ylabel) {
        g.save(); g.translate(11, T + ph / 2); g.rotate(-Math.PI / 2);
        g.textAlign = "center"; g.textBaseline = "middle"; g.fillText(this.opts.ylabel, 0, 0);
        g.restore();
      }
      // plot area
      g.save();
      g.beginPath(); g.rect(L, T, pw, ph); g.clip();
      const ex = this.extras;
      if (ex.circle) {
        g.strokeStyle = "#7d8a97"; g.lineWidth = 1; g.setLineDash([4, 3]);
        g.beginPath();
        g.ellipse(X(0), Y(0), Math.abs(X(1) - X(0)), Math.abs(Y(1) - Y(0)), 0, 0, 2 * Math.PI);
        g.stroke(); g.setLineDash([]);
      }
      for (const h of ex.hlines || []) {
        g.strokeStyle = h.color || "#b3261e"; g.lineWidth = 1; g.setLineDash(h.dash || [6, 4]);
        g.beginPath(); g.moveTo(L, Y(h.y)); g.lineTo(L + pw, Y(h.y)); g.stroke();
        g.setLineDash([]);
        if (h.label) { g.fillStyle = h.color || "#b3261e"; g.textAlign = "right";
          const below = h.y >= (y0 + y1) / 2;
          g.textBaseline = below ? "top" : "bottom";
          g.fillText(h.label, L + pw - 4, Y(h.y) + (below ? 2 : -2)); }
      }
      for (const v of ex.vlines || []) {
        if (xlog && v.x <= 0) continue;
        g.strokeStyle = v.color || MUTED; g.lineWidth = 1; g.setLineDash(v.dash || [2, 3]);
        g.beginPath(); g.moveTo(X(v.x), T); g.lineTo(X(v.x), T + ph); g.stroke();
        g.setLineDash([]);
        if (v.label) { g.fillStyle = v.color || MUTED; g.textAlign = "left";
          g.textBaseline = "top"; g.fillText(v.label, X(v.x) + 3, T + 2); }
      }
      for (const s of this.series) this._drawSeries(g, s, X, Y, xlog);
      g.restore();
      g.strokeStyle = FRAME; g.lineWidth = 1; g.strokeRect(L + 0.5, T + 0.5, pw, ph);
      if (hasLegend) this._legend(g, L, 11, L + pw);
      if (this.cursor) this._readout(g, X, Y, L, T, pw, ph, xlog);
    }

    // value readout under the mouse: nearest sample of every curve (lines), nearest marker
    _readout(g, X, Y, L, T, pw, ph, xlog) {
      const [cx, cy] = this.cursor;
      if (cx < L || cx > L + pw || cy < T || cy > T + ph) return;
      const lines = [];
      let best = null;
      for (const s of this.series) {
        const xs = s.x, ys = s.y, n = ys.length;
        if (!n) continue;
        if (s.marker) {
          for (let i = 0; i < n; i++) {
            const d = Math.hypot(X(xs[i]) - cx, Y(ys[i]) - cy);
            if (d < 12 && (!best || d < best.d)) best = { d: d, x: xs[i], y: ys[i] };
          }
          continue;
        }
        let lo = 0, hi = n - 1;  // x ascending: bisect on the pixel position
        while (hi - lo > 1) { const m = (lo + hi) >> 1; if (X(xs[m]) < cx) lo = m; else hi = m; }
        const i = Math.abs(X(xs[lo]) - cx) < Math.abs(X(xs[hi]) - cx) ? lo : hi;
        if (!lines.length) lines.push({ text: (this.opts.xname || "x") + " = " +
          Number(xs[i]).toPrecision(5), color: INK, px: X(xs[i]) });
        if (s.label) lines.push({ text: s.label + ": " + Number(ys[i]).toPrecision(5),
          color: s.color });
      }
      if (best) {
        const r = Math.hypot(best.x, best.y);
        lines.push({ text: "z = " + best.x.toFixed(5) + (best.y < 0 ? " − " : " + ") +
          Math.abs(best.y).toFixed(5) + "j", color: INK });
        lines.push({ text: "|z| = " + r.toFixed(6), color: INK });
      }
      if (!lines.length) return;
      if (lines[0].px !== undefined) {
        g.strokeStyle = "rgba(29,39,51,0.45)"; g.lineWidth = 1; g.setLineDash([3, 3]);
        g.beginPath(); g.moveTo(lines[0].px, T); g.lineTo(lines[0].px, T + ph); g.stroke();
        g.setLineDash([]);
      }
      g.font = FONT; g.textAlign = "left"; g.textBaseline = "middle";
      const w = Math.max(...lines.map((l) => g.measureText(l.text).width)) + 12;
      const h = lines.length * 14 + 6;
      let bx = cx + 12, by = cy + 12;
      if (bx + w > L + pw) bx = cx - 12 - w;
      if (by + h > T + ph) by = Math.max(T, cy - 12 - h);
      g.fillStyle = "rgba(255,255,255,0.94)"; g.strokeStyle = "#b9c2cc";
      g.fillRect(bx, by, w, h); g.strokeRect(bx + 0.5, by + 0.5, w, h);
      lines.forEach((l, k) => { g.fillStyle = l.color; g.fillText(l.text, bx + 6, by + 10 + k * 14); });
    }

    _drawSeries(g, s, X, Y, xlog) {
      const xs = s.x, ys = s.y, n = ys.length;
      g.strokeStyle = s.color; g.fillStyle = s.color; g.lineWidth = s.width || 1.5;
      g.setLineDash(s.dash || []);
      if (!s.marker) {
        g.beginPath();
        let pen = false;
        for (let i = 0; i < n; i++) {
          const x = xs[i], y = ys[i];
          if (!isFinite(x) || !isFinite(y) || (xlog && x <= 0)) { pen = false; continue; }
          const px = X(x), py = Y(Math.max(-1e12, Math.min(1e12, y)));
          if (pen) g.lineTo(px, py); else { g.moveTo(px, py); pen = true; }
        }
        g.stroke(); g.setLineDash([]);
        return;
      }
      g.setLineDash([]);
      const r = s.size || 3;
      for (let i = 0; i < n; i++) {
        if (!isFinite(xs[i]) || !isFinite(ys[i])) continue;
        const px = X(xs[i]), py = Y(ys[i]);
        if (s.colors) { g.strokeStyle = s.colors[i]; g.fillStyle = s.colors[i]; }
        g.beginPath();
        if (s.marker === "x") {
          g.moveTo(px - r, py - r); g.lineTo(px + r, py + r);
          g.moveTo(px - r, py + r); g.lineTo(px + r, py - r); g.stroke();
        } else if (s.marker === "o") {
          g.arc(px, py, r, 0, 2 * Math.PI); g.stroke();
        } else {
          g.arc(px, py, r, 0, 2 * Math.PI); g.fill();
        }
      }
    }

    _legend(g, x, y, xmax) {
      // one row above the plot area: no curve is ever hidden behind it
      const items = this.series.filter((q) => q.label);
      g.font = FONT; g.textBaseline = "middle"; g.textAlign = "left";
      let xx = x;
      for (const s of items) {
        const w = g.measureText(s.label).width + 34;
        if (xx + w > xmax && xx > x) break;
        g.strokeStyle = s.legendColor || s.color; g.fillStyle = s.legendColor || s.color;
        g.lineWidth = s.width || 1.5;
        if (s.marker) {
          g.beginPath();
          if (s.marker === "x") { g.moveTo(xx + 7, y - 3); g.lineTo(xx + 13, y + 3);
            g.moveTo(xx + 7, y + 3); g.lineTo(xx + 13, y - 3); g.stroke(); }
          else if (s.marker === "o") { g.arc(xx + 10, y, 3, 0, 2 * Math.PI); g.stroke(); }
          else { g.arc(xx + 10, y, 2.5, 0, 2 * Math.PI); g.fill(); }
        } else {
          g.setLineDash(s.dash || []);
          g.beginPath(); g.moveTo(xx + 2, y); g.lineTo(xx + 20, y); g.stroke();
          g.setLineDash([]);
        }
        g.fillStyle = INK; g.fillText(s.label, xx + 24, y);
        xx += w;
      }
    }
  }

  window.GpcPlot = { Chart: Chart };
})();
