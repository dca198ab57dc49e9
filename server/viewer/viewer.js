// The trajopt viewer (server/viewer.h): draws the documents the server's
// /viewer/api returns, or the one `trajopt plan --html` put in
// window.TRAJOPT_DOCUMENT. A document is {robot, scene, motion, plan,
// progress}: link geometry in link frames, objects in the world, and every
// drawn link's pose [x, y, z, qx, qy, qz, qw] at each time of the motion.
// The browser interpolates poses between points; it has no kinematics.
'use strict';

(function () {
  const $ = (id) => document.getElementById(id);
  const standalone = window.TRAJOPT_DOCUMENT !== undefined;

  // ------------------------------------------------------------- drawing
  const canvas = $('canvas');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xf7f8fa);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 200);
  camera.up.set(0, 0, 1);  // ROS: z up
  camera.position.set(2.2, -1.8, 1.6);
  const controls = new THREE.OrbitControls(camera, canvas);
  controls.target.set(0.3, 0, 0.4);
  controls.update();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f99, 0.8));
  const sun = new THREE.DirectionalLight(0xffffff, 0.6);
  sun.position.set(2, -3, 5);
  scene.add(sun);
  const grid = new THREE.GridHelper(4, 40, 0xb8bec8, 0xdde1e6);
  grid.rotation.x = Math.PI / 2;  // into the xy plane
  scene.add(grid);

  const robotMaterial = new THREE.MeshPhongMaterial({ color: 0xe07b39, flatShading: true });
  const sceneMaterial = new THREE.MeshPhongMaterial({
    color: 0x6f8fb3, flatShading: true, transparent: true, opacity: 0.75 });

  function setPose(object, p, offset) {
    const o = offset || 0;
    object.position.set(p[o], p[o + 1], p[o + 2]);
    object.quaternion.set(p[o + 3], p[o + 4], p[o + 5], p[o + 6]);
  }

  // One shape: three.js cylinders run along y, URDF's along z.
  function shapeMesh(g, material) {
    let geometry;
    const alongZ = new THREE.Matrix4().makeRotationX(Math.PI / 2);
    switch (g.type) {
      case 'box':
        geometry = new THREE.BoxBufferGeometry(g.size[0], g.size[1], g.size[2]);
        break;
      case 'sphere':
        geometry = new THREE.SphereBufferGeometry(g.radius, 24, 16);
        break;
      case 'cylinder':
        geometry = new THREE.CylinderBufferGeometry(g.radius, g.radius, g.length, 32);
        geometry.applyMatrix(alongZ);
        break;
      case 'capsule': {
        const group = new THREE.Group();
        const body = new THREE.CylinderBufferGeometry(g.radius, g.radius, g.length, 32);
        body.applyMatrix(alongZ);
        group.add(new THREE.Mesh(body, material));
        for (const z of [-g.length / 2, g.length / 2]) {
          const cap = new THREE.Mesh(new THREE.SphereBufferGeometry(g.radius, 24, 12), material);
          cap.position.z = z;
          group.add(cap);
        }
        setPose(group, g.pose);
        return group;
      }
      case 'mesh':
        geometry = new THREE.BufferGeometry();
        geometry.setAttribute('position',
                              new THREE.BufferAttribute(new Float32Array(g.vertices), 3));
        geometry.setIndex(g.triangles);
        geometry.computeVertexNormals();
        break;
      default:
        throw new Error('unknown shape ' + g.type);
    }
    const mesh = new THREE.Mesh(geometry, material);
    setPose(mesh, g.pose);
    return mesh;
  }

  let shown = new THREE.Group();  // what the current document draws
  scene.add(shown);
  let links = [];                 // one group per drawn link, in motion order
  let motion = null;              // {times, poses}

  function clearShown() {
    scene.remove(shown);
    shown.traverse((o) => { if (o.geometry) o.geometry.dispose(); });
    shown = new THREE.Group();
    scene.add(shown);
    links = [];
    motion = null;
  }

  function show(doc) {
    clearShown();
    if (doc.scene) {
      for (const object of doc.scene.objects) shown.add(shapeMesh(object.geometry, sceneMaterial));
    }
    if (doc.robot) {
      for (const link of doc.robot.links) {
        const group = new THREE.Group();
        group.name = link.name;
        for (const g of link.geometry) group.add(shapeMesh(g, robotMaterial));
        shown.add(group);
        links.push(group);
      }
    }
    motion = doc.motion || null;
    const duration = motionDuration();
    $('play').disabled = $('scrubber').disabled = !motion || duration <= 0;
    setTime(0);
    frame(true);
    playing = duration > 0;
    $('play').textContent = playing ? 'Pause' : 'Play';
    fitCamera();
  }

  function fitCamera() {
    const box = new THREE.Box3().setFromObject(shown);
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    controls.target.copy(center);
    // From the front left and above (ROS: x forward, z up).
    camera.position.copy(center).add(new THREE.Vector3(0.45, -1, 0.55).normalize()
                                       .multiplyScalar(1.1 * size));
    camera.near = size / 100;
    camera.far = size * 20;
    camera.updateProjectionMatrix();
    controls.update();
  }

  // ------------------------------------------------------------ the motion
  let time = 0;
  let playing = false;
  let last = null;

  function motionDuration() {
    return motion && motion.times.length ? motion.times[motion.times.length - 1] : 0;
  }

  const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
  // Every link at time t: positions lerped, orientations slerped between
  // the two points around t.
  function poseLinks(t) {
    if (!motion || !motion.poses.length) return;
    const times = motion.times;
    let i = 0;
    while (i + 1 < times.length && times[i + 1] < t) ++i;
    const j = Math.min(i + 1, times.length - 1);
    const span = times[j] - times[i];
    const a = span > 0 ? Math.min(Math.max((t - times[i]) / span, 0), 1) : 0;
    const pi = motion.poses[i], pj = motion.poses[j];
    links.forEach((link, l) => {
      const o = 7 * l;
      link.position.set(pi[o] + a * (pj[o] - pi[o]), pi[o + 1] + a * (pj[o + 1] - pi[o + 1]),
                        pi[o + 2] + a * (pj[o + 2] - pi[o + 2]));
      qa.set(pi[o + 3], pi[o + 4], pi[o + 5], pi[o + 6]);
      qb.set(pj[o + 3], pj[o + 4], pj[o + 5], pj[o + 6]);
      link.quaternion.copy(qa).slerp(qb, a);
    });
  }

  function setTime(t) {
    const duration = motionDuration();
    time = Math.min(Math.max(t, 0), duration);
    $('time').textContent = 't = ' + time.toFixed(3) + ' s / ' + duration.toFixed(3) + ' s';
    $('scrubber').value = duration > 0 ? Math.round(1000 * time / duration) : 0;
    poseLinks(time);
  }

  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) ||
        canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
      renderer.setSize(w, h, false);
      camera.aspect = w / Math.max(h, 1);
      camera.updateProjectionMatrix();
    }
  }

  function frame(once) {
    const now = performance.now();
    if (playing && last !== null) {
      const duration = motionDuration();
      // Loop, resting half a second at the goal.
      let t = time + (now - last) / 1000;
      if (t > duration + 0.5) t = 0;
      setTime(t);
      if (t > duration) time = t;
    }
    last = now;
    resize();
    renderer.render(scene, camera);
    if (!once) requestAnimationFrame(() => frame(false));
  }

  $('play').addEventListener('click', () => {
    playing = !playing;
    $('play').textContent = playing ? 'Pause' : 'Play';
  });
  $('scrubber').addEventListener('input', () => {
    playing = false;
    $('play').textContent = 'Play';
    setTime(motionDuration() * $('scrubber').value / 1000);
  });

  // ------------------------------------------------------ the iterations
  let progress = [];

  function drawChart() {
    const chart = $('chart');
    const ctx = chart.getContext('2d');
    ctx.clearRect(0, 0, chart.width, chart.height);
    $('iteration-count').textContent = String(progress.length);
    const lastIteration = progress[progress.length - 1];
    $('last-iteration').textContent = lastIteration === undefined ? '' :
      '(merit ' + lastIteration.merit.toPrecision(6) + ', violation ' +
      lastIteration.max_violation.toPrecision(3) + ')';
    if (progress.length < 1) return;
    // log10 of merit (orange) and of the largest violation (blue).
    const series = [[progress.map((p) => p.merit), '#e07b39'],
                    [progress.map((p) => p.max_violation), '#3468a8']];
    const logs = series.map(([values]) => values.map((v) => Math.log10(Math.max(v, 1e-9))));
    const all = [].concat(...logs);
    const lo = Math.min(...all), hi = Math.max(...all);
    const x = (i) => 8 + (chart.width - 16) * (progress.length > 1 ? i / (progress.length - 1) : 0.5);
    const y = (v) => chart.height - 8 - (chart.height - 16) * (hi > lo ? (v - lo) / (hi - lo) : 0.5);
    series.forEach(([, color], s) => {
      ctx.strokeStyle = color;
      ctx.beginPath();
      logs[s].forEach((v, i) => (i ? ctx.lineTo(x(i), y(v)) : ctx.moveTo(x(i), y(v))));
      ctx.stroke();
    });
  }

  function showDocument(doc, title) {
    $('title').textContent = title;
    $('summary').textContent = doc.plan ? JSON.stringify(doc.plan, null, 1) : '';
    show(doc);
  }

  requestAnimationFrame(() => frame(false));
  window.addEventListener('resize', () => frame(true));

  if (standalone) {
    const doc = window.TRAJOPT_DOCUMENT;
    $('sidebar').hidden = true;
    $('progress').hidden = true;  // a result carries no iterations
    showDocument(doc, doc.title || 'plan');
    return;
  }

  // ------------------------------------------------ the server's API
  let token = sessionStorage.getItem('trajopt-token') || '';
  let selected = null;  // {kind, id}
  let stream = null;    // the AbortController of the open event stream

  function headers() {
    return token ? { Authorization: 'Bearer ' + token } : {};
  }

  async function api(path) {
    const response = await fetch('api/' + path, { headers: headers(), cache: 'no-store' });
    const body = await response.json();
    if (!response.ok) {
      const error = new Error(body.code + ' ' + body.reason + ': ' + body.message);
      error.status = response.status;
      throw error;
    }
    return body;
  }

  function status(message) { $('status').textContent = message || ''; }

  function renderList(ul, items, kind, id, label, state) {
    ul.textContent = '';
    for (const item of items) {
      const li = document.createElement('li');
      li.dataset.kind = kind;
      li.dataset.id = item[id];
      const button = document.createElement('button');
      button.type = 'button';
      button.title = item[id];
      button.textContent = label(item);
      if (state) {
        const span = document.createElement('span');
        span.className = 'state ' + item.state;
        span.textContent = item.state;
        button.appendChild(span);
      }
      if (selected && selected.kind === kind && selected.id === item[id]) {
        button.classList.add('selected');
      }
      button.addEventListener('click', () => select(kind, item[id]));
      li.appendChild(button);
      ul.appendChild(li);
    }
  }

  async function refreshLists() {
    try {
      const [plans, robots, scenes] = await Promise.all([api('plans'), api('robots'), api('scenes')]);
      renderList($('plans'), plans, 'plan', 'request_id', (p) => p.request_id, true);
      renderList($('robots'), robots, 'robot', 'robot_id', (r) => r.name + ' (' + r.dof_count + ' DOF)');
      renderList($('scenes'), scenes, 'scene', 'scene_id', (s) => s.scene_id + ' v' + s.version);
      if (!selected && location.hash.length > 1) selectFromHash();
    } catch (error) {
      status(error.message);
    }
  }

  function selectFromHash() {
    const params = new URLSearchParams(location.hash.slice(1));
    for (const kind of ['plan', 'robot', 'scene']) {
      if (params.has(kind)) return select(kind, params.get(kind));
    }
  }

  // Server-sent events read with fetch, which (unlike EventSource) can
  // send the bearer token.
  async function follow(id) {
    stream = new AbortController();
    const response = await fetch('api/plan/events?id=' + encodeURIComponent(id),
                                 { headers: headers(), signal: stream.signal });
    if (!response.ok) throw new Error('events: HTTP ' + response.status);
    const reader = response.body.getReader();
    const decoder = new TextDecoder();
    let buffer = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buffer += decoder.decode(value, { stream: true });
      let end;
      while ((end = buffer.indexOf('\n\n')) >= 0) {
        const block = buffer.slice(0, end);
        buffer = buffer.slice(end + 2);
        let event = 'message', data = '';
        for (const line of block.split('\n')) {
          if (line.startsWith('event: ')) event = line.slice(7);
          if (line.startsWith('data: ')) data += line.slice(6);
        }
        if (event === 'progress') {
          progress.push(JSON.parse(data));
          drawChart();
        } else if (event === 'done') {
          return;
        }
      }
    }
  }

  async function select(kind, id) {
    selected = { kind, id };
    history.replaceState(null, '', '#' + kind + '=' + encodeURIComponent(id));
    if (stream) stream.abort();
    stream = null;
    status('');
    try {
      const doc = await api(kind + '?id=' + encodeURIComponent(id));
      if (!selected || selected.id !== id) return;
      showDocument(doc, kind + ' ' + id);
      progress = [];
      drawChart();
      if (kind === 'plan') {
        // The iterations so far, then live as they come; for a running
        // plan, then the result's motion.
        await follow(id);
        if (doc.plan.state === 'running' && selected && selected.id === id) {
          showDocument(await api('plan?id=' + encodeURIComponent(id)), 'plan ' + id);
        }
      }
    } catch (error) {
      if (error.name !== 'AbortError') status(error.message);
    }
    refreshLists();
  }

  $('token-save').addEventListener('click', () => {
    token = $('token').value.trim();
    sessionStorage.setItem('trajopt-token', token);
    refreshLists();
  });

  // With --tokens even /viewer/api/info needs one: a 401 says so.
  function start(tokens) {
    $('token-section').hidden = !tokens;
    refreshLists();
    setInterval(refreshLists, 2000);
  }
  api('info').then((info) => start(info.tokens)).catch((error) => {
    if (error.status === 401) return start(true);
    status(error.message);
  });
})();
