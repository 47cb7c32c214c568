// locoman playback: replays meshcat commands into meshcat's viewer, then drives the
// animation with its own clock (play/pause, time slider, speed, mode timeline). With an
// overlay (a simulation of the plan), a second, translucent robot and box and a second
// timeline play on the same clock.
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
  const [tx, ty, tz] = data.target; // world z-up -> three.js y-up
  viewer.controls.target.set(tx, tz, -ty);
  viewer.controls.update();
  if (viewer.animator.folder && viewer.animator.folder.hide) viewer.animator.folder.hide();
  if (data.overlay) makeOverlay(data.overlay);

  // The overlaid robot and box: clones of the plan's meshes (three.js clones share their
  // geometry, so the meshes are sent once) with one translucent tinted material.
  function makeOverlay(o) {
    const mesh = (path) => viewer.scene_tree.find([...path, "<object>"]).object;
    const material = mesh(["locoman", "robot", o.meshes[0]]).material.clone();
    material.color.set(o.color);
    Object.assign(material, { transparent: true, opacity: o.opacity, depthWrite: false });
    const ghost = (src, path) => {
      const copy = mesh(src).clone();
      copy.material = material;
      viewer.set_object(path, copy);
    };
    for (const name of o.meshes) ghost(["locoman", "robot", name], [...o.root, "robot", name]);
    ghost(["locoman", "box"], [...o.root, "box"]);
  }

  const st = { index: -1, t: 0, playing: false, speed: 1, last: null };
  const cur = () => data.solutions[st.index];
  const fmt = (x) => x.toFixed(2);

  function fitPane() {
    const c = viewer.renderer.domElement;
    if (c.clientWidth !== pane.clientWidth || c.clientHeight !== pane.clientHeight) {
      viewer.set_3d_pane_size(pane.clientWidth, pane.clientHeight);
    }
  }

  // [timeline element, its bands] of the plan, and of the overlay when there is one.
  const tracks = (s) => [[$("lm-timeline"), s.bands]].concat(
    s.overlay ? [[$("lm-overlay-timeline"), s.overlay.bands]] : []);

  function apply() {
    const s = cur();
    viewer.animator.seek(st.t); // each track clamps at its own end: a finished motion holds
    viewer.set_dirty();
    $("lm-slider").value = s.duration > 0 ? Math.round((1000 * st.t) / s.duration) : 0;
    $("lm-time").textContent = `t = ${fmt(st.t)} / ${fmt(s.duration)} s`;
    for (const c of document.querySelectorAll(".lm-cursor")) {
      c.style.left = `${s.duration > 0 ? (100 * st.t) / s.duration : 0}%`;
    }
    for (const [box, all] of tracks(s)) {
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

  // Bands of one timeline on the page's time axis [0, T] (T: the longer motion).
  function timeline(box, bands, T) {
    box.innerHTML = "";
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
    return end;
  }

  function timelines(s) {
    const T = s.duration || 1;
    const [[plan, bands], sim] = tracks(s);
    const end = timeline(plan, bands, T);
    let text = `at t = ${fmt(end.start)} s: ${end.label}`;
    if (sim) {
      timeline(sim[0], sim[1], T);
      text += ` · ${data.overlay.labels[1]} until t = ${fmt(s.overlay.duration)} s`;
    }
    if ($("lm-overlay-row")) $("lm-overlay-row").style.display = sim ? "" : "none";
    $("lm-final-label").textContent = text;
  }

  function select(which) {
    let i = typeof which === "number" ? which : data.solutions.findIndex((s) => s.key === String(which));
    if (i < 0 || i >= data.solutions.length) i = 0;
    st.index = i;
    const s = cur();
    viewer.handle_command_bytearray(bytes(s.animation));
    // Active actions, advanced by seek() only: meshcat's own clock stays paused.
    for (const a of viewer.animator.actions) a.play();
    $("lm-title").textContent = s.title;
    $("lm-arrow").textContent = s.arrow;
    if ($("lm-select")) $("lm-select").value = String(i);
    if (data.overlay) viewer.scene_tree.find(data.overlay.root).object.visible = !!s.overlay;
    timelines(s);
    seek(0);
  }

  function tick(now) {
    if (st.playing && st.index >= 0) {
      if (st.last !== null) {
        st.t += ((now - st.last) / 1000) * st.speed;
        if (st.t > cur().duration) st.t = $("lm-loop").checked ? 0 : cur().duration;
        if (!$("lm-loop").checked && st.t >= cur().duration) setPlaying(false);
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
  document.addEventListener("keydown", (e) => {
    if (e.code === "Space" && !["INPUT", "SELECT", "BUTTON"].includes(e.target.tagName)) {
      e.preventDefault();
      toggle();
    }
  });
  $("lm-slider").addEventListener("input", (e) => seek((e.target.value / 1000) * cur().duration));
  $("lm-speed").addEventListener("change", (e) => { st.speed = Number(e.target.value); });
  for (const box of document.querySelectorAll(".lm-timeline")) {
    box.addEventListener("click", (e) => {
      const r = e.currentTarget.getBoundingClientRect();
      seek(((e.clientX - r.left) / r.width) * cur().duration);
    });
  }
  if ($("lm-select")) {
    $("lm-select").addEventListener("change", (e) => select(Number(e.target.value)));
  }
  const legend = $("lm-legend");
  const swatch = (style, text) => {
    const span = document.createElement("span");
    span.innerHTML = `<span class="lm-swatch" style="${style}"></span>`;
    span.appendChild(document.createTextNode(text));
    legend.appendChild(span);
  };
  if (data.overlay) {
    const [plan, sim] = data.overlay.labels;
    swatch("background:#8a8f96", `${plan} (solid)`);
    swatch(`background:${data.overlay.color};opacity:${data.overlay.opacity}`,
      `${sim}, translucent`);
  }
  for (const f of data.interfaces) swatch(`background:${f.color}`, f.name);
  legend.appendChild(Object.assign(document.createElement("span"), { id: "lm-arrow" }));

  const hash = new URLSearchParams(location.hash.slice(1));
  select(hash.has("solution") ? hash.get("solution") : 0);
  if (hash.has("t")) seek(Number(hash.get("t")));
  setPlaying(!hash.has("paused") && !hash.has("t"));
  window.addEventListener("hashchange", () => {
    const h = new URLSearchParams(location.hash.slice(1));
    if (h.has("solution")) select(h.get("solution"));
  });
  window.locoman = {
    seek, select,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    get time() { return st.t; },
    get duration() { return cur().duration; },
    get overlay() { return cur().overlay; },
    get solution() { return cur().key; },
    keys: data.solutions.map((s) => s.key),
    viewer,
    ready: true,
  };
  requestAnimationFrame(tick);
})();
