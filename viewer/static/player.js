// locoman playback: replays meshcat commands into meshcat's viewer, then drives the
// animation with its own clock (play/pause, time slider, speed, mode timeline). Overlays
// (a simulation of the plan, or other solutions as ghosts) are translucent robots and
// boxes on the same clock, each with its own timeline row.
// The camera frames the solution's bounds (every body over every frame, and the table)
// at the window's aspect ratio, again on every resize. Every change of time renders the
// 3-D view at once, so the time label and the pose on screen always agree.
// URL fragment: #solution=KEY&t=SECONDS&paused. Scripting: window.locoman.
(function () {
  "use strict";
  const data = JSON.parse(document.getElementById("lm-data").textContent);
  const $ = (id) => document.getElementById(id);
  const pane = $("meshcat-pane");
  const viewer = new MeshCat.Viewer(pane);
  const bytes = (b64) => {
    const s = atob(b64);
    const a = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  };
  for (const c of data.scene) viewer.handle_command_bytearray(bytes(c));
  if (viewer.animator.folder && viewer.animator.folder.hide) viewer.animator.folder.hide();
  if (data.overlay) makeOverlays(data.overlay);

  // The translucent robots and boxes: clones of the plan's meshes (three.js clones share
  // their geometry, so the meshes are sent once), one tinted material per overlay.
  function makeOverlays(o) {
    const mesh = (path) => viewer.scene_tree.find([...path, "<object>"]).object;
    o.roots.forEach((root, k) => {
      const material = mesh(["locoman", "robot", o.meshes[0]]).material.clone();
      material.color.set(o.colors[k]);
      Object.assign(material, { transparent: true, opacity: o.opacity, depthWrite: false });
      const ghost = (src, path) => {
        const copy = mesh(src).clone();
        copy.material = material;
        viewer.set_object(path, copy);
      };
      for (const name of o.meshes) ghost(["locoman", "robot", name], [...root, "robot", name]);
      ghost(["locoman", "box"], [...root, "box"]);
    });
  }

  // st.posed: the time the scene's objects were last seeked to; st.drawn: the time of the
  // pose the canvas last drew (meshcat's own loop renders too, after orbiting).
  const st = { index: -1, t: 0, playing: false, speed: 1, last: null, posed: 0, drawn: null };
  const cur = () => data.solutions[st.index];
  const fmt = (x) => x.toFixed(2);
  const render = viewer.render.bind(viewer);
  viewer.render = () => { render(); st.drawn = st.posed; };

  // ------------------------------------------------------------------ camera
  // World (z up) -> three.js (y up), as meshcat's scene root rotates it.
  const three = ([x, y, z]) => [x, z, -y];
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const add = (a, b) => a.map((v, i) => v + b[i]);
  const mul = (a, s) => a.map((v) => v * s);
  const dot = (a, b) => a.reduce((s, v, i) => s + v * b[i], 0);
  const norm = (a) => mul(a, 1 / Math.hypot(...a));
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
    a[0] * b[1] - a[1] * b[0]];
  const MARGIN = 0.9; // share of the half-frame the bounds may use

  // Place the camera on the fixed viewing direction (data.camera -> data.target) so that
  // every corner of the solution's bounds (robot, box, table) projects inside the frame,
  // centred, at the canvas's aspect ratio.
  function fitCamera() {
    const cam = viewer.camera;
    const c = viewer.renderer.domElement;
    const aspect = c.clientWidth > 0 && c.clientHeight > 0 ? c.clientWidth / c.clientHeight : 1;
    cam.fov = data.fov;
    cam.aspect = aspect;
    cam.updateProjectionMatrix();
    const corners = [];
    for (const [lo, hi] of cur().bounds) {
      for (const x of [lo[0], hi[0]]) for (const y of [lo[1], hi[1]]) for (const z of [lo[2], hi[2]]) {
        corners.push(three([x, y, z]));
      }
    }
    const lo = [0, 1, 2].map((i) => Math.min(...cur().bounds.map((b) => b[0][i])));
    const hi = [0, 1, 2].map((i) => Math.max(...cur().bounds.map((b) => b[1][i])));
    const f = norm(sub(three(data.target), three(data.camera)));
    const r = norm(cross(f, [0, 1, 0]));
    const u = cross(r, f);
    const tv = Math.tan((data.fov * Math.PI) / 360) * MARGIN;
    const th = tv * aspect;
    let centre = mul(add(three(lo), three(hi)), 0.5);
    let dist = 1;
    for (let pass = 0; pass < 8; pass++) {
      const rel = corners.map((p) => sub(p, centre)).map((d) => [dot(d, r), dot(d, u), dot(d, f)]);
      dist = Math.max(...rel.map(([x, y, z]) => Math.max(Math.abs(x) / th, Math.abs(y) / tv) - z));
      // shift the centre so that the projected extremes sit symmetrically in the frame
      const px = rel.map(([x, , z]) => x / ((dist + z) * th));
      const py = rel.map(([, y, z]) => y / ((dist + z) * tv));
      const mx = (Math.max(...px) + Math.min(...px)) / 2;
      const my = (Math.max(...py) + Math.min(...py)) / 2;
      if (Math.abs(mx) < 1e-4 && Math.abs(my) < 1e-4) break;
      centre = add(centre, add(mul(r, mx * dist * th), mul(u, my * dist * tv)));
    }
    cam.near = Math.max(0.01, dist / 100);
    cam.far = dist * 20 + 50;
    cam.position.set(...sub(centre, mul(f, dist)));
    viewer.controls.target.set(...centre);
    viewer.controls.update();
    cam.updateProjectionMatrix();
    render();
    st.drawn = st.posed;
  }

  // The 3-D pane fills the window between the header and the bottom bar (whose height
  // depends on the number of timeline rows); a new size refits the camera.
  function fitPane() {
    const bottom = `${$("lm-bottom").offsetHeight}px`;
    if (pane.style.bottom !== bottom) pane.style.bottom = bottom;
    const c = viewer.renderer.domElement;
    if (c.clientWidth !== pane.clientWidth || c.clientHeight !== pane.clientHeight) {
      viewer.set_3d_pane_size(pane.clientWidth, pane.clientHeight);
      if (st.index >= 0) fitCamera();
    }
  }
  window.addEventListener("resize", fitPane);

  // --------------------------------------------------------------- timelines
  // [timeline element, its bands] of the plan, then of each overlay.
  const tracks = () => [...document.querySelectorAll("#lm-rows .lm-timeline")].map(
    (box, k) => [box, k === 0 ? cur().bands : cur().overlays[k - 1].bands]);

  function apply() {
    const s = cur();
    st.posed = st.t;
    viewer.animator.seek(st.t); // each track clamps at its own end: a finished motion holds
    render(); // now, not at meshcat's next frame: the label below shows this pose
    st.drawn = st.posed;
    $("lm-slider").value = s.duration > 0 ? Math.round((1000 * st.t) / s.duration) : 0;
    $("lm-time").textContent = `t = ${fmt(st.t)} / ${fmt(s.duration)} s`;
    for (const c of document.querySelectorAll(".lm-cursor")) {
      c.style.left = `${s.duration > 0 ? (100 * st.t) / s.duration : 0}%`;
    }
    for (const [box, all] of tracks()) {
      const bands = box.querySelectorAll(".lm-band");
      bands.forEach((b, k) => {
        const band = all[k];
        const on = st.t >= band.start && (st.t < band.end || k === bands.length - 1);
        b.style.outline = on ? "2px solid #333" : "none";
      });
    }
  }

  function setPlaying(on) {
    st.playing = on;
    st.last = null;
    $("lm-play").textContent = on ? "pause" : "play";
  }

  function seek(t) {
    st.t = Math.max(0, Math.min(cur().duration, Number(t)));
    apply();
  }

  // Bands of one timeline on the page's time axis [0, T] (T: the longest motion).
  function timeline(box, bands, T) {
    for (const b of bands.slice(0, -1)) {
      const d = document.createElement("div");
      d.className = "lm-band";
      d.style.left = `${(100 * b.start) / T}%`;
      d.style.width = `${(100 * (b.end - b.start)) / T}%`;
      d.textContent = b.label;
      d.title = `${b.label}\n${b.mode}\n${fmt(b.start)}–${fmt(b.end)} s`;
      d.addEventListener("click", (e) => { e.stopPropagation(); seek(b.start); });
      box.appendChild(d);
    }
    const end = bands[bands.length - 1];
    const marker = document.createElement("div");
    marker.className = "lm-final";
    marker.style.left = `calc(${(100 * end.start) / T}% - 3px)`;
    marker.title = `${end.label}\n${end.mode}`;
    box.appendChild(marker);
    const cursor = document.createElement("div");
    cursor.className = "lm-cursor";
    box.appendChild(cursor);
    box.addEventListener("click", (e) => {
      const r = e.currentTarget.getBoundingClientRect();
      seek(((e.clientX - r.left) / r.width) * cur().duration);
    });
    return end;
  }

  // One row per motion: the plan's (labelled when there are overlays), then each overlay's.
  function timelines(s) {
    const rows = $("lm-rows");
    rows.innerHTML = "";
    const T = s.duration || 1;
    const many = s.overlays.length > 0;
    rows.className = many ? "lm-many" : "";
    const row = (label, bands, id) => {
      const div = document.createElement("div");
      div.className = "lm-row";
      if (many) {
        const span = document.createElement("span");
        span.className = "lm-row-label";
        span.textContent = label;
        span.title = label;
        div.appendChild(span);
      }
      const box = document.createElement("div");
      box.className = "lm-timeline";
      if (id) box.id = id;
      box.title = `${label}: mode timeline, one band per stage`;
      div.appendChild(box);
      rows.appendChild(div);
      return timeline(box, bands, T);
    };
    const end = row(data.overlay ? data.overlay.plan : "plan", s.bands, "lm-timeline");
    let text = `at t = ${fmt(end.start)} s: ${end.label}`;
    for (const o of s.overlays) {
      row(o.label, o.bands, null);
      text += ` · ${o.label} until t = ${fmt(o.duration)} s`;
    }
    $("lm-final-label").textContent = text;
  }

  // ------------------------------------------------------------------ legend
  const swatch = (parent, style, text) => {
    const span = document.createElement("span");
    span.innerHTML = `<span class="lm-swatch" style="${style}"></span>`;
    span.appendChild(document.createTextNode(text));
    parent.appendChild(span);
  };

  function legend(s) {
    const box = $("lm-legend");
    box.innerHTML = "";
    if (s.overlays.length) {
      swatch(box, "background:#8a8f96", `${data.overlay.plan} (solid)`);
      for (const o of s.overlays) {
        swatch(box, `background:${data.overlay.colors[o.index]};opacity:${data.overlay.opacity}`,
          `${o.label}, translucent`);
      }
    }
    for (const f of data.interfaces) swatch(box, `background:${f.color}`, f.name);
    // One scale per interface kind: a palm's 20 N is as visible as a foot's 350 N.
    const n = (x) => `${Number(x.toPrecision(3))} N`;
    const arrows = $("lm-arrows");
    arrows.innerHTML = "";
    const head = document.createElement("span");
    head.id = "lm-arrow";
    head.textContent = `force arrows${s.overlays.length ? ` (${data.overlay.plan})` : ""}, 1 cm =`;
    arrows.appendChild(head);
    for (const a of s.arrows) {
      const span = document.createElement("span");
      span.className = "lm-scale";
      span.dataset.kind = a.kind;
      span.dataset.newtonPerCm = String(a.newton_per_cm);
      span.title = a.interfaces.join(", ");
      span.textContent = `${n(a.newton_per_cm)} at the ${a.kind}`;
      arrows.appendChild(span);
    }
    if (s.sliding && s.sliding.length) {
      const ring = document.createElement("span");
      ring.id = "lm-slide";
      ring.textContent = `white disc: sliding contact (${s.sliding.join(", ")})`;
      arrows.appendChild(ring);
    }
  }

  // --------------------------------------------------------------- selection
  function select(which) {
    let i = typeof which === "number" ? which : data.solutions.findIndex((s) => s.key === String(which));
    if (i < 0 || i >= data.solutions.length) i = 0;
    st.index = i;
    const s = cur();
    viewer.handle_command_bytearray(bytes(s.animation));
    // Active actions, advanced by seek() only: meshcat's own clock stays paused.
    for (const a of viewer.animator.actions) a.play();
    $("lm-title").textContent = s.title;
    if ($("lm-select")) $("lm-select").value = String(i);
    if (data.overlay) {
      data.overlay.roots.forEach((root, k) => {
        viewer.scene_tree.find(root).object.visible = s.overlays.some((o) => o.index === k);
      });
    }
    timelines(s);
    legend(s);
    fitPane();
    fitCamera();
    seek(0);
  }

  function tick(now) {
    if (st.playing && st.index >= 0) {
      if (st.last !== null) {
        const T = cur().duration;
        st.t += ((now - st.last) / 1000) * st.speed;
        if (st.t >= T) {
          if ($("lm-loop").checked && T > 0) st.t %= T; // wrap: the pose and label of t mod T
          else { st.t = T; setPlaying(false); }
        }
        apply();
      }
      st.last = now;
    }
    fitPane();
    requestAnimationFrame(tick);
  }

  function toggle() {
    if (!st.playing && st.t >= cur().duration) seek(0); // play again from the start
    setPlaying(!st.playing);
  }
  $("lm-play").addEventListener("click", toggle);
  $("lm-fit").addEventListener("click", fitCamera);
  document.addEventListener("keydown", (e) => {
    if (["INPUT", "SELECT", "BUTTON"].includes(e.target.tagName)) return;
    if (e.code === "Space") {
      e.preventDefault();
      toggle();
    } else if (e.key === "f") fitCamera();
  });
  $("lm-slider").addEventListener("input", (e) => seek((e.target.value / 1000) * cur().duration));
  $("lm-speed").addEventListener("change", (e) => { st.speed = Number(e.target.value); });
  if ($("lm-select")) {
    $("lm-select").addEventListener("change", (e) => select(Number(e.target.value)));
  }

  const hash = new URLSearchParams(location.hash.slice(1));
  // #video: what a recording shows (viewer.video): no buttons, no meshcat panel
  if (hash.has("video")) document.body.classList.add("lm-video");
  select(hash.has("solution") ? hash.get("solution") : 0);
  if (hash.has("t")) seek(Number(hash.get("t")));
  setPlaying(!hash.has("paused") && !hash.has("t"));
  window.addEventListener("hashchange", () => {
    const h = new URLSearchParams(location.hash.slice(1));
    if (h.has("solution")) select(h.get("solution"));
  });
  window.locoman = {
    seek, select, fitCamera,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    setSpeed: (x) => { st.speed = Number(x); },
    get time() { return st.t; },
    get drawn() { return st.drawn; },
    get playing() { return st.playing; },
    get duration() { return cur().duration; },
    get overlays() { return cur().overlays; },
    get overlay() { return cur().overlays.length ? cur().overlays[0] : null; },
    get bounds() { return cur().bounds; },
    get solution() { return cur().key; },
    keys: data.solutions.map((s) => s.key),
    titles: data.solutions.map((s) => s.title),
    viewer,
    ready: true,
  };
  requestAnimationFrame(tick);
})();
