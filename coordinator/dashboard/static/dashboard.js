// locoman dashboard: polls /api/state every second (while the tab is shown) and redraws
// the page from it.
// No library: the charts are inline SVG built here; every text goes in through
// textContent, so nothing of the database is parsed as HTML.
"use strict";

(function () {
  const POLL_MS = 1000;
  const SVG = "http://www.w3.org/2000/svg";
  const view = { run: null, verdict: "all", family: "", a: null, b: null };
  const status = { polls: 0, last: null, error: null };
  window.dashboard = status;

  const hashRun = /(?:^#|&)run=(\d+)/.exec(location.hash);
  if (hashRun) view.run = Number(hashRun[1]);

  function $(id) { return document.getElementById(id); }

  function el(tag, attrs, children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v !== null && v !== undefined) node.setAttribute(k, v);
    }
    for (const c of children || []) {
      node.append(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return node;
  }

  function svg(tag, attrs, text) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (text !== undefined) node.textContent = text;
    return node;
  }

  function num(x, digits) {
    if (x === null || x === undefined) return "–";
    if (typeof x === "boolean") return x ? "yes" : "no";
    if (typeof x !== "number") return String(x);
    if (Number.isInteger(x)) return String(x);
    return Math.abs(x) >= 100 ? x.toFixed(1) : x.toPrecision(digits || 3);
  }

  function fill(tbody, rows) {
    tbody.replaceChildren(...rows);
  }

  function cells(values, texts) {
    return values.map((v, k) => el("td", texts && texts.includes(k) ? { class: "text" } : {}, [v]));
  }

  // ---- runs table --------------------------------------------------------------------
  function drawRuns(runs) {
    const rows = runs.map((r) => {
      const rules = r.rules;
      const tr = el("tr", { id: `run-row-${r.run_id}`, "data-run": r.run_id });
      const values = [
        r.run_id, r.scenario, r.status, rules.rules || "?", rules.expansion || "?",
        rules.order || "?", num(rules.goal_only_at_limit), rules.depth, rules.seed,
        `${r.iterations}/${r.budget}`, r.feasible, r.pruned, r.solutions, r.validated,
        num(r.first_solution_s), num(r.elapsed_s),
      ];
      const fields = [
        "run", "scenario", "status", "rules", "expansion", "order", "goal_only", "depth",
        "seed", "iterations", "feasible", "pruned", "solutions", "validated", "first",
        "elapsed",
      ];
      values.forEach((v, k) => {
        const td = el("td", { "data-f": fields[k] }, [v]);
        if (k >= 1 && k <= 5) td.classList.add("text");
        if (k === 2) td.classList.add(`status-${r.status}`);
        if (k === 2 && r.reason) td.title = r.reason;
        tr.append(td);
      });
      if (r.run_id === view.run) tr.classList.add("selected");
      tr.addEventListener("click", () => {
        view.run = r.run_id;
        view.family = "";
        history.replaceState(null, "", `#run=${r.run_id}`); // a reload shows the same run
        refresh();
      });
      return tr;
    });
    fill($("runs").tBodies[0], rows);
  }

  // ---- discovery curve ---------------------------------------------------------------
  function ticks(max, n) {
    if (max <= 0) return [0];
    const raw = max / n;
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
    const out = [];
    for (let t = 0; t <= max + 1e-9; t += step) out.push(t);
    return out;
  }

  function stepPath(times, sx, sy, tEnd) {
    let d = `M${sx(0)},${sy(0)}`;
    times.forEach((t, k) => { d += ` L${sx(t)},${sy(k)} L${sx(t)},${sy(k + 1)}`; });
    return d + ` L${sx(tEnd)},${sy(times.length)}`;
  }

  function drawCurve(curve) {
    const W = 700, H = 230, L = 46, R = 150, T = 12, B = 32;
    const tEnd = Math.max(curve.elapsed_s, ...curve.to_s, 1e-3);
    const yMax = Math.max(curve.to_s.length, 1);
    const sx = (t) => (L + (t / tEnd) * (W - L - R)).toFixed(1);
    const sy = (n) => (H - B - (n / yMax) * (H - T - B)).toFixed(1);
    const root = svg("svg", { width: W, height: H, id: "curve-svg" });
    for (const t of ticks(tEnd, 6)) {
      root.append(svg("line", { x1: sx(t), x2: sx(t), y1: H - B, y2: H - B + 4, stroke: "#888" }));
      root.append(svg("text", { x: sx(t), y: H - B + 15, "text-anchor": "middle" }, num(t)));
    }
    for (const n of ticks(yMax, 4)) {
      root.append(svg("line", { x1: L - 4, x2: W - R, y1: sy(n), y2: sy(n), stroke: "#eee" }));
      root.append(svg("text", { x: L - 6, y: Number(sy(n)) + 4, "text-anchor": "end" }, num(n)));
    }
    root.append(svg("text", { x: (W - R + L) / 2, y: H - 4, "text-anchor": "middle" },
      "time since the run started [s]"));
    root.append(svg("path", { d: stepPath(curve.to_s, sx, sy, tEnd), fill: "none",
      stroke: "#888", "stroke-width": 1.5, class: "to-curve" }));
    root.append(svg("path", { d: stepPath(curve.validated_s, sx, sy, tEnd), fill: "none",
      stroke: "#1a6", "stroke-width": 2, class: "validated-curve" }));
    if (curve.first_solution_s !== null) {
      const x = sx(curve.first_solution_s);
      root.append(svg("line", { x1: x, x2: x, y1: T, y2: H - B, stroke: "#c60",
        "stroke-dasharray": "4 3", id: "first-solution" }));
      root.append(svg("circle", { cx: x, cy: sy(1), r: 4, fill: "#c60" }));
    }
    const legend = [
      ["#888", `TO solves: ${curve.to_s.length}`],
      ["#1a6", `validated: ${curve.validated_s.length}`],
      ["#c60", curve.first_solution_s === null ? "no solution yet"
        : `first solution: ${num(curve.first_solution_s)} s`],
    ];
    legend.forEach(([color, text], k) => {
      const y = T + 12 + k * 18;
      root.append(svg("rect", { x: W - R + 10, y: y - 9, width: 10, height: 10, fill: color }));
      root.append(svg("text", { x: W - R + 26, y: y, class: `legend-${k}` }, text));
    });
    $("curve").replaceChildren(root);
  }

  // ---- solve-time histograms ---------------------------------------------------------
  function drawHistogram(d, title) {
    const W = 330, H = 180, L = 34, R = 8, T = 36, B = 30;
    const root = svg("svg", { width: W, height: H, id: `hist-${d.kind}` });
    const head = d.count === 0 ? `${title}: no finished jobs`
      : `${title}: ${d.count} jobs, ${num(d.total_s)} s in all`;
    root.append(svg("text", { x: 6, y: 12 }, head));
    if (d.count > 0) {
      root.append(svg("text", { x: 6, y: 25, class: "quantiles" }, `median ${num(d.median_s)} s` +
        ` · p10 ${num(d.p10_s)} · p90 ${num(d.p90_s)} · max ${num(d.max_s)}`));
    }
    if (d.count > 0) {
      const top = Math.max(...d.counts);
      const n = d.counts.length;
      const bw = (W - L - R) / n;
      d.counts.forEach((c, k) => {
        const h = (c / top) * (H - T - B);
        root.append(svg("rect", { x: L + k * bw + 0.5, y: H - B - h, width: Math.max(bw - 1, 1),
          height: h, fill: "#4363d8" }));
      });
      root.append(svg("text", { x: L, y: H - B + 14, "text-anchor": "start" }, "0"));
      root.append(svg("text", { x: W - R, y: H - B + 14, "text-anchor": "end" },
        `${num(d.edges[d.edges.length - 1])} s`));
      root.append(svg("text", { x: L - 4, y: T + 8, "text-anchor": "end" }, String(top)));
      root.append(svg("text", { x: (W + L) / 2, y: H - 4, "text-anchor": "middle" },
        "solver time [s]"));
    }
    return root;
  }

  // ---- the selected run --------------------------------------------------------------
  function drawRun(v) {
    const section = $("run-section");
    if (!v) { section.hidden = true; return; }
    section.hidden = false;
    const r = v.run, rules = r.rules;
    $("run-title").textContent = `Run ${r.run_id}: ${r.scenario} (${r.status})`;
    $("run-summary").textContent =
      `rules ${rules.rules || "?"} (expansion ${rules.expansion || "?"}, order ` +
      `${rules.order || "?"}, goal only at limit ${num(rules.goal_only_at_limit)}) · depth ` +
      `${rules.depth} · β ${num(rules.beta)} · seed ${rules.seed} · cache ` +
      `${rules.use_cache ? "on" : "off"}${rules.simulate ? " · simulate" : ""} · iterations ` +
      `${r.iterations}/${r.budget} · elapsed ${num(r.elapsed_s)} s` +
      (r.reason ? ` · ${r.reason}` : "");
    drawCurve(v.curve);
    fill($("depths").tBodies[0], v.depths.map((d) => el("tr", {}, cells(
      [d.depth, d.nodes, d.feasible, d.pruned, d.failed, d.goal]))));
    $("times").replaceChildren(drawHistogram(v.kin, "kinematic (8)"),
      drawHistogram(v.to, "trajectory optimisation (10)"));
    fill($("families").tBodies[0], v.families.map((f) => el("tr", {}, [
      el("td", { class: "text" }, [f.family]),
      el("td", {}, [f.count]),
      el("td", {}, [f.simulated ? `${f.executed} of ${f.simulated}` : "–"]),
      el("td", { class: "text" }, [el("a", { href: `/solution/${f.best}`, target: "_blank",
        class: "play" }, [`play #${f.best}`])]),
    ])));
    const select = $("f-family");
    const options = ["", ...v.family_names];
    if (select.options.length !== options.length ||
        options.some((o, k) => select.options[k].value !== o)) {
      select.replaceChildren(...options.map((o) => el("option", { value: o }, [o || "all"])));
    }
    select.value = view.family;
    $("f-verdict").value = view.verdict;
    fill($("solutions").tBodies[0], v.solutions.map((s) => el("tr", { "data-solution": s.id }, [
      el("td", {}, [`#${s.id}`]),
      el("td", { class: `text ${s.validated ? "validated" : "failed"}` },
        [s.validated ? "validated" : "failed"]),
      el("td", { class: "text" }, [s.family]),
      ...cells([num(s.cost, 4), num(s.j_kin), num(s.j_to), num(s.solve_time_s), s.modes]),
      el("td", { class: "text" }, [s.sim]),
      el("td", { class: "text" }, [s.has_trajectory
        ? el("a", { href: `/solution/${s.id}`, target: "_blank" }, ["play"]) : "–"]),
    ])));
    $("solutions-count").textContent = v.solutions_matching > v.solutions.length
      ? `${v.solutions.length} shown of ${v.solutions_matching}`
      : `${v.solutions_matching} solutions`;
  }

  // ---- comparison --------------------------------------------------------------------
  function drawCompareChoices(runs) {
    const ids = runs.map((r) => r.run_id);
    if (view.a === null && ids.length >= 2) { view.a = ids[1]; view.b = ids[0]; }
    for (const [key, id] of [["a", "cmp-a"], ["b", "cmp-b"]]) {
      const select = $(id);
      const have = Array.from(select.options).map((o) => Number(o.value));
      if (have.join() !== ids.join()) {
        select.replaceChildren(...runs.map((r) => el("option", { value: r.run_id },
          [`run ${r.run_id} (${r.scenario}, ${r.rules.rules || "?"})`])));
      }
      if (view[key] !== null) select.value = String(view[key]);
    }
  }

  function drawCompare(c) {
    const tbody = $("compare").tBodies[0];
    if (!c) { fill(tbody, []); return; }
    $("cmp-head-a").textContent = `run ${c.a.run_id}`;
    $("cmp-head-b").textContent = `run ${c.b.run_id}`;
    fill(tbody, c.rows.map((row) => {
      const tr = el("tr", { "data-key": row.key }, [
        el("th", { class: "text" }, [row.label]), el("td", {}, [num(row.a)]),
        el("td", {}, [num(row.b)]),
      ]);
      if (JSON.stringify(row.a) !== JSON.stringify(row.b)) tr.classList.add("differs");
      return tr;
    }));
  }

  // ---- polling -----------------------------------------------------------------------
  function query() {
    const p = new URLSearchParams();
    if (view.run !== null) p.set("run", view.run);
    p.set("verdict", view.verdict);
    if (view.family) p.set("family", view.family);
    if (view.a !== null && view.b !== null) { p.set("a", view.a); p.set("b", view.b); }
    return `/api/state?${p}`;
  }

  let timer = null;
  let busy = false;

  async function refresh() {
    if (busy) return;
    clearTimeout(timer);
    if (document.hidden) return; // a hidden tab does not poll; it asks again when shown
    busy = true;
    try {
      const response = await fetch(query(), { cache: "no-store" });
      const doc = await response.json();
      if (response.status === 404) {
        // a run the address or a choice named is not in this database: back to the defaults
        view.run = null; view.a = null; view.b = null;
      }
      if (!response.ok) throw new Error(doc.error || response.statusText);
      draw(doc);
      status.error = null;
      $("error").textContent = "";
    } catch (err) {
      status.error = String(err.message || err);
      $("error").textContent = `error: ${status.error}`;
    } finally {
      busy = false;
      timer = setTimeout(refresh, POLL_MS);
    }
  }

  function draw(doc) {
    if (view.run === null && doc.run) view.run = doc.run.run.run_id;
    $("db").textContent = doc.db;
    $("coordinator").textContent = doc.coordinator_live ? "live" : "not live";
    $("updated").textContent = new Date(doc.now * 1000).toLocaleTimeString();
    drawRuns(doc.runs);
    drawRun(doc.run);
    const hadPair = view.a !== null && view.b !== null;
    drawCompareChoices(doc.runs);
    drawCompare(doc.compare);
    status.polls += 1;
    status.last = doc;
    if (!hadPair && view.a !== null) refresh_soon();
  }

  function refresh_soon() { setTimeout(refresh, 0); }

  $("f-verdict").addEventListener("change", (e) => { view.verdict = e.target.value; refresh(); });
  $("f-family").addEventListener("change", (e) => { view.family = e.target.value; refresh(); });
  $("cmp-a").addEventListener("change", (e) => { view.a = Number(e.target.value); refresh(); });
  $("cmp-b").addEventListener("change", (e) => { view.b = Number(e.target.value); refresh(); });
  document.addEventListener("visibilitychange", () => { if (!document.hidden) refresh(); });
  refresh();
})();
