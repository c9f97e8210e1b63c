// graspless plan viewer: draws the JSON document of the page's "plan-data" script element with three.js
// (window.GRASPLESS_THREE). Units: m, N, N·m; world z up. URL hash: #frame=N or #frame=last
// shows that frame paused; #play starts playing. window.graspless exposes the state for tests.
(function () {
  "use strict";
  const T = window.GRASPLESS_THREE;
  const data = JSON.parse(document.getElementById("plan-data").textContent);
  const frames = decodeFrames(data.frames);

  // The frames come as little-endian typed arrays in base64 (planner/outputs/viewer.py: _packed_frames).
  function decodeFrames(packed) {
    function array(b64, Type) {
      const text = atob(b64), bytes = new Uint8Array(text.length);
      for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
      return new Type(bytes.buffer);
    }
    const pose = array(packed.pose, Float32Array), z = array(packed.z, Float32Array);
    const segment = array(packed.segment, Uint32Array);
    const linkStart = array(packed.link_start, Uint32Array), linkGeometry = array(packed.link_geometry, Uint16Array);
    const linkPose = halves(array(packed.link_pose, Uint16Array));
    const forceStart = array(packed.force_start, Uint32Array), force = halves(array(packed.force, Uint16Array));
    const out = [];
    for (let k = 0; k < packed.count; k++) {
      const links = [], forces = [];
      const P = { p: new T.Vector3(pose[7 * k], pose[7 * k + 1], pose[7 * k + 2]),
                  q: new T.Quaternion(pose[7 * k + 3], pose[7 * k + 4], pose[7 * k + 5], pose[7 * k + 6]) };
      for (let j = linkStart[k]; j < linkStart[k + 1]; j++) { // object frame -> world
        const r = linkPose.subarray(7 * j, 7 * j + 7);
        const p = new T.Vector3(r[0], r[1], r[2]).applyQuaternion(P.q).add(P.p);
        const q = P.q.clone().multiply(new T.Quaternion(r[3], r[4], r[5], r[6]).normalize());
        links.push([linkGeometry[j], [p.x, p.y, p.z, q.x, q.y, q.z, q.w]]);
      }
      for (let j = forceStart[k]; j < forceStart[k + 1]; j++) {
        const c = Array.from(force.subarray(6 * j, 6 * j + 6));
        for (let i = 3; i < 6; i++) c[i] *= packed.force_scale; // [N]
        forces.push(c);
      }
      out.push({ pose: Array.from(pose.subarray(7 * k, 7 * k + 7)), z: Number.isNaN(z[k]) ? null : z[k],
                 segment: segment[k], links: links, forces: forces });
    }
    return out;
  }
  // IEEE half floats (numpy's float16) to numbers.
  function halves(bits) {
    const out = new Float32Array(bits.length);
    for (let i = 0; i < bits.length; i++) {
      const h = bits[i], sign = h & 0x8000 ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
      out[i] = e === 0 ? sign * f * 2 ** -24 : (e === 31 ? (f ? NaN : sign * Infinity) : sign * (1 + f / 1024) * 2 ** (e - 15));
    }
    return out;
  }
  const FPS = 30; // frames of the plan per second at 1x

  // --- colours: viridis on [0, z_max]; inf at the top, no equilibrium grey ---------------------
  const VIRIDIS = [[0.267, 0.005, 0.329], [0.229, 0.322, 0.546], [0.128, 0.567, 0.551], [0.369, 0.789, 0.383],
                   [0.993, 0.906, 0.144]];
  function zNumber(z) { return z === "inf" ? Infinity : (z === "-inf" || z === null ? -Infinity : z); }
  function colour(z) {
    z = zNumber(z);
    if (!(z >= 0)) return new T.Color().setRGB(0.6, 0.6, 0.6, T.SRGBColorSpace);
    const t = Math.min(1, z / data.z_max) * (VIRIDIS.length - 1);
    const i = Math.min(VIRIDIS.length - 2, Math.floor(t)), f = t - i;
    const a = VIRIDIS[i], b = VIRIDIS[i + 1]; // sRGB values, as in matplotlib
    return new T.Color().setRGB(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]),
                                T.SRGBColorSpace);
  }
  function zText(z) {
    z = zNumber(z);
    return z === Infinity ? "inf" : (z === -Infinity ? "none" : z.toFixed(4));
  }

  // --- renderer, camera, lights ------------------------------------------------------------------
  const view = document.getElementById("view");
  const renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(view.clientWidth, view.clientHeight);
  view.appendChild(renderer.domElement);
  const scene = new T.Scene();
  scene.background = new T.Color(0.96, 0.965, 0.97);
  scene.add(new T.AmbientLight(0xffffff, 0.55));
  const sun = new T.DirectionalLight(0xffffff, 1.6);
  sun.position.set(1, -2, 3);
  scene.add(sun);

  const b = data.table.bounds, h = data.table.height;
  const span = Math.max(b[0][1] - b[0][0], b[1][1] - b[1][0]);
  // The camera frames the plan: every written pose and every obstacle, seen from the front left above.
  const lo = [Infinity, Infinity, h], hi = [-Infinity, -Infinity, h];
  const points = frames.map((f) => f.pose).concat(...data.obstacles.map((o) => o.vertices),
                                                 ...frames.map((f) => f.links.map((l) => l[1])));
  for (const p of points) for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
  const centre = new T.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  const dims = [0, 1, 2].map((k) => {
    const v = data.object.vertices.map((p) => p[k]); return Math.max(...v) - Math.min(...v); });
  const extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], 2 * (hi[2] - lo[2]), 4 * Math.max(...dims));
  const camera = new T.PerspectiveCamera(40, view.clientWidth / view.clientHeight, extent / 500, span * 20);
  camera.up.set(0, 0, 1);
  camera.position.set(centre.x - 0.3 * extent, centre.y - 1.35 * extent, centre.z + 1.0 * extent);
  const controls = new T.OrbitControls(camera, renderer.domElement);
  controls.target.copy(centre);
  controls.update();

  // --- the table, patches, obstacles ------------------------------------------------------------
  function meshOf(body, material) {
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(new Float32Array(body.vertices.flat()), 3));
    g.setIndex(body.faces.flat());
    g.computeVertexNormals();
    return new T.Mesh(g, material);
  }
  function edgesOf(mesh, colourHex) {
    return new T.LineSegments(new T.EdgesGeometry(mesh.geometry, 20), new T.LineBasicMaterial({ color: colourHex }));
  }
  const table = new T.Mesh(new T.PlaneGeometry(1.2 * (b[0][1] - b[0][0]), 1.2 * (b[1][1] - b[1][0])),
                           new T.MeshStandardMaterial({ color: 0xd9d4c7, roughness: 0.95 }));
  table.position.set(centre.x, centre.y, h - 1e-4);
  scene.add(table);
  const grid = new T.GridHelper(span * 1.2, Math.round(span * 1.2 / 0.1), 0xb0aa9a, 0xc8c2b2);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(centre.x, centre.y, h);
  scene.add(grid);
  for (const p of data.table.patches) {
    const body = { vertices: p.polygon.map(([x, y]) => [x, y, h + 2e-4]), faces: [] };
    for (let i = 1; i + 1 < p.polygon.length; i++) body.faces.push([0, i, i + 1]);
    scene.add(meshOf(body, new T.MeshBasicMaterial({ color: 0x7fb3e6, transparent: true, opacity: 0.6,
                                                     side: T.DoubleSide })));
  }
  for (const o of data.obstacles) {
    const m = meshOf(o, new T.MeshStandardMaterial({ color: 0x6b6f76, roughness: 0.8 }));
    scene.add(m, edgesOf(m, 0x3a3d42));
  }

  // --- the object, pusher spheres, finger links, force arrows -----------------------------------
  // Translucent, so that the contact forces under and inside it show.
  const objectMaterial = new T.MeshStandardMaterial({ color: 0xffffff, roughness: 0.6, transparent: true,
                                                      opacity: 0.72, depthWrite: false });
  const object = meshOf(data.object, objectMaterial);
  object.add(edgesOf(object, 0x222222));
  scene.add(object);
  const ghost = meshOf(data.object, new T.MeshBasicMaterial({ color: 0xd62728, wireframe: true }));
  scene.add(ghost);
  // The second track (graspless simulate): the simulated object at each frame, and its COM's path.
  const simulated = data.simulated || null;
  const simObject = meshOf(data.object, new T.MeshStandardMaterial({ color: 0x2ca02c, roughness: 0.6, transparent: true,
                                                                    opacity: 0.45, depthWrite: false }));
  simObject.add(edgesOf(simObject, 0x1b7a1b));
  simObject.visible = false;
  scene.add(simObject);
  if (simulated) {
    const xyz = [];
    for (let k = 0; k + 1 < simulated.length; k++) {
      if (simulated[k] && simulated[k + 1]) xyz.push(...simulated[k].slice(0, 3), ...simulated[k + 1].slice(0, 3));
    }
    const g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(new Float32Array(xyz), 3));
    scene.add(new T.LineSegments(g, new T.LineBasicMaterial({ color: 0x2ca02c })));
  }
  const sphereGeometry = new T.SphereGeometry(Math.max(data.pusher_radius, 0.003), 20, 12);
  const sphereMaterial = new T.MeshStandardMaterial({ color: 0xe45756 });
  const spheres = [];
  function linkMesh(g) {
    const material = new T.MeshStandardMaterial({ color: new T.Color().setRGB(...g.colour, T.SRGBColorSpace),
                                                  roughness: 0.5 });
    let geometry;
    if (g.kind === "box") geometry = new T.BoxGeometry(...g.size);
    else if (g.kind === "sphere") geometry = new T.SphereGeometry(g.radius, 20, 12);
    else if (g.kind === "cylinder" || g.kind === "capsule") {
      geometry = g.kind === "cylinder" ? new T.CylinderGeometry(g.radius, g.radius, g.length, 24)
        : new T.CapsuleGeometry(g.radius, g.length, 8, 24);
      geometry.rotateX(Math.PI / 2); // three's run along y, URDF's along z
    } else return meshOf(g, material);
    return new T.Mesh(geometry, material);
  }
  // Meshes per geometry, one for each finger that shows it in a frame (two fingers of one robot share geometries).
  const links = data.link_geometries.map(() => []);
  function linkInstance(g, n) {
    while (links[g].length <= n) { const m = linkMesh(data.link_geometries[g]); scene.add(m); links[g].push(m); }
    return links[g][n];
  }
  const arrows = [];
  let largest = 0;
  for (const f of frames) for (const c of f.forces) largest = Math.max(largest, Math.hypot(c[3], c[4], c[5]));
  const objectSize = dims.slice().sort((a, c) => a - c)[1]; // the median size: the scale of arrows
  const metresPerNewton = largest > 0 ? 0.8 * objectSize / largest : 0;
  document.getElementById("notes").textContent =
    "Blue arrows: nominal contact forces (least squeeze), " + (largest > 0 ? (1 / metresPerNewton).toFixed(2) +
    " N per metre drawn" : "none") + (data.weakest ? "; at the weakest pose (red wireframe) the limiting " +
    "disturbance: force (red) to the same scale, moment (purple) as the force that makes it at " +
    (100 * objectSize).toFixed(0) + " cm." : ".");

  function pose(f) {
    const [x, y, z, qx, qy, qz, qw] = f.pose;
    return { p: new T.Vector3(x, y, z), q: new T.Quaternion(qx, qy, qz, qw) };
  }
  function toWorld(P, v) { return new T.Vector3(v[0], v[1], v[2]).applyQuaternion(P.q).add(P.p); }
  function rotate(P, v) { return new T.Vector3(v[0], v[1], v[2]).applyQuaternion(P.q); }

  // --- the COM's path, coloured by z ---------------------------------------------------------------
  if (frames.length > 1) {
    const g = new T.BufferGeometry(), xyz = [], rgb = [];
    for (let k = 0; k + 1 < frames.length; k++) {
      for (const f of [frames[k], frames[k + 1]]) { xyz.push(f.pose[0], f.pose[1], f.pose[2]); const c = colour(frames[k].z); rgb.push(c.r, c.g, c.b); }
    }
    g.setAttribute("position", new T.BufferAttribute(new Float32Array(xyz), 3));
    g.setAttribute("color", new T.BufferAttribute(new Float32Array(rgb), 3));
    scene.add(new T.LineSegments(g, new T.LineBasicMaterial({ vertexColors: true })));
  }

  // --- the weakest pose and its limiting disturbance --------------------------------------------
  function label(text, colourCss) {
    const canvas = document.createElement("canvas");
    canvas.width = 256; canvas.height = 64;
    const ctx = canvas.getContext("2d");
    ctx.font = "bold 30px sans-serif";
    ctx.fillStyle = "rgba(255,255,255,0.85)";
    ctx.fillRect(0, 8, Math.min(256, ctx.measureText(text).width + 16), 46);
    ctx.fillStyle = colourCss;
    ctx.fillText(text, 8, 42);
    const sprite = new T.Sprite(new T.SpriteMaterial({ map: new T.CanvasTexture(canvas), depthTest: false }));
    sprite.scale.set(0.16 * extent, 0.04 * extent, 1); // readable at the camera's distance
    return sprite;
  }
  if (data.weakest) {
    const w = data.weakest, P = pose(frames[w.frame]);
    ghost.position.copy(P.p); ghost.quaternion.copy(P.q);
    // Drawn to the contact forces' scale: a force in N per metre, a moment as the force that makes it
    // at the object's size (N·m / size per metre); both from the COM.
    const d = w.disturbance, force = rotate(P, d.slice(0, 3)), moment = rotate(P, d.slice(3, 6));
    const fN = force.length(), mNm = moment.length();
    const perNewton = metresPerNewton > 0 ? metresPerNewton : objectSize / Math.max(fN, mNm / objectSize, 1e-9);
    const arrow = (direction, length, colourHex) => new T.ArrowHelper(direction, P.p, length, colourHex,
      Math.min(0.3 * length, 0.25 * objectSize), Math.min(0.2 * length, 0.12 * objectSize));
    if (fN > 0) {
      const length = fN * perNewton, s = label(fN.toFixed(3) + " N", "#d62728");
      s.position.copy(P.p.clone().add(force.clone().normalize().multiplyScalar(length + 0.3 * objectSize)));
      scene.add(arrow(force.clone().normalize(), length, 0xd62728), s);
    }
    if (mNm > 0) {
      const length = mNm / objectSize * perNewton, s = label(mNm.toFixed(3) + " N·m", "#9467bd");
      s.position.copy(P.p.clone().add(moment.clone().normalize().multiplyScalar(length + 0.3 * objectSize)));
      scene.add(arrow(moment.clone().normalize(), length, 0x9467bd), s);
    }
  } else {
    ghost.visible = false;
  }

  // --- the legend and the panel -----------------------------------------------------------------
  const bar = document.getElementById("bar"), ctx = bar.getContext("2d");
  for (let i = 0; i < bar.width; i++) {
    ctx.fillStyle = "#" + colour(data.z_max * i / (bar.width - 1)).getHexString();
    ctx.fillRect(i, 0, 1, bar.height);
  }
  document.getElementById("zmid").textContent = (data.z_max / 2).toFixed(3);
  document.getElementById("zhi").textContent = data.z_max.toFixed(3) + " (and inf)";
  document.getElementById("title").textContent = data.title;
  document.getElementById("minz").textContent = zText(data.min_z);
  const running = [];
  let least = Infinity; // poses without a z (null) leave the running minimum as it was
  for (const f of frames) { if (f.z !== null) least = Math.min(least, zNumber(f.z)); running.push(least); }

  // --- one frame --------------------------------------------------------------------------------
  const slider = document.getElementById("time");
  slider.max = String(Math.max(0, frames.length - 1));
  let current = 0;
  function show(k) {
    current = Math.max(0, Math.min(frames.length - 1, k));
    const f = frames[current];
    if (!f) return;
    const P = pose(f);
    object.position.copy(P.p); object.quaternion.copy(P.q);
    objectMaterial.color.copy(colour(f.z));
    if (simulated && simulated[current]) {
      const S = pose({ pose: simulated[current] });
      simObject.position.copy(S.p); simObject.quaternion.copy(S.q); simObject.visible = true;
    } else simObject.visible = false;
    const centres = data.segments[f.segment].spheres;
    centres.forEach((c, i) => {
      if (!spheres[i]) { spheres[i] = new T.Mesh(sphereGeometry, sphereMaterial); scene.add(spheres[i]); }
      spheres[i].position.copy(toWorld(P, c)); spheres[i].visible = true;
    });
    for (let i = centres.length; i < spheres.length; i++) spheres[i].visible = false;
    for (const pool of links) for (const m of pool) m.visible = false;
    const used = links.map(() => 0);
    for (const [g, [x, y, z, qx, qy, qz, qw]] of f.links) {
      const m = linkInstance(g, used[g]++);
      m.position.set(x, y, z); m.quaternion.set(qx, qy, qz, qw); m.visible = true;
    }
    f.forces.forEach((c, i) => {
      if (!arrows[i]) { arrows[i] = new T.ArrowHelper(new T.Vector3(0, 0, 1), new T.Vector3(), 0.1, 0x1f77b4); scene.add(arrows[i]); }
      const force = rotate(P, c.slice(3, 6)), n = force.length();
      const length = n * metresPerNewton;
      if (n > 0) { // every force is drawn, however small
        arrows[i].position.copy(toWorld(P, c.slice(0, 3))); // from the contact point, along the force on the object
        arrows[i].setDirection(force.clone().normalize());
        arrows[i].setLength(length, Math.min(0.3 * length, 0.15 * objectSize), Math.min(0.2 * length, 0.08 * objectSize));
        arrows[i].visible = true;
      } else arrows[i].visible = false;
    });
    for (let i = f.forces.length; i < arrows.length; i++) arrows[i].visible = false;
    const s = data.segments[f.segment];
    document.getElementById("segment").textContent = (f.segment + 1) + " / " + data.segments.length;
    document.getElementById("mode").textContent = s.label;
    document.getElementById("segz").textContent = zText(s.z);
    document.getElementById("z").textContent = zText(f.z);
    document.getElementById("running").textContent = zText(running[current]);
    slider.value = String(current);
    renderer.render(scene, camera);
  }

  // --- playing ----------------------------------------------------------------------------------
  let playing = false, last = null, position = 0;
  const button = document.getElementById("play"), speed = document.getElementById("speed");
  function tick(now) {
    if (!playing) return;
    if (last !== null) position += (now - last) / 1000 * FPS * Number(speed.value);
    last = now;
    if (position >= frames.length - 1) { position = frames.length - 1; setPlaying(false); }
    show(Math.floor(position));
    if (playing) requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on; last = null;
    button.textContent = on ? "Pause" : "Play";
    if (on) {
      if (position >= frames.length - 1) position = 0;
      requestAnimationFrame(tick);
    }
  }
  button.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", () => { position = Number(slider.value); show(position); });
  controls.addEventListener("change", () => renderer.render(scene, camera));
  window.addEventListener("resize", () => {
    camera.aspect = view.clientWidth / view.clientHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(view.clientWidth, view.clientHeight);
    renderer.render(scene, camera);
  });

  const hash = new URLSearchParams(window.location.hash.slice(1));
  const start = hash.get("frame") === "last" ? frames.length - 1 : Number(hash.get("frame") || 0);
  position = start;
  show(start);
  if (hash.has("play")) setPlaying(true);
  window.graspless = {
    frames: frames.length, show: (k) => { position = k; show(k); }, current: () => current,
    visible: () => ({ links: links.flat().filter((m) => m.visible).length,
                      forces: arrows.filter((a) => a.visible).length, spheres: spheres.filter((m) => m.visible).length,
                      simulated: simObject.visible }),
    ready: true,
  };
})();
