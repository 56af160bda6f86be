// 3D view of plans (planner.view.scene): poses are computed in Python; this script only
// places meshes, interpolating between the recorded frames, and draws every plan in its
// own viewport of one WebGL canvas (one shared camera, one time slider).
import * as THREE from 'three';

const DATA = JSON.parse(document.getElementById('view-data').textContent);
const PLANS = DATA.plans;
const T_END = Math.max(...PLANS.map((p) => p.t[p.t.length - 1]));
const SPEEDS = [0.25, 1, 2, 5, 10];
const GRID_SIZE = 8; // [m] the world grid's side, one line a metre
const GRID_DEPTH = 2.5; // [m] the grid's plane below the system's centre of mass
const BODY_COLORS = [0x4e79a7, 0xf28e2b, 0xe15759, 0x76b7b2, 0x59a14f, 0xedc948, 0xb07aa1, 0xff9da7, 0x9c755f];
const state = { t: 0, playing: true, speed: 1, last: null, azimuth: 0.8, elevation: 0.45, distance: 9.0 };

function decodeBytes(text) {
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes.buffer;
}

function decodeInt16(text) {
  return new Int16Array(decodeBytes(text));
}

function element(tag, attrs, parent, text) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  if (text !== undefined) el.textContent = text;
  if (parent) parent.appendChild(el);
  return el;
}

// ------------------------------------------------------------------ scene

function shapeGeometry(shape) {
  switch (shape.type) {
    case 'box':
      return new THREE.BoxGeometry(shape.size[0], shape.size[1], shape.size[2]);
    case 'cylinder':
      return new THREE.CylinderGeometry(shape.radius, shape.radius, shape.length, 28).rotateX(Math.PI / 2);
    case 'capsule':
      return new THREE.CapsuleGeometry(shape.radius, shape.length, 6, 20).rotateX(Math.PI / 2);
    case 'sphere':
      return new THREE.SphereGeometry(shape.radius, 24, 16);
    case 'mesh': {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(decodeBytes(shape.positions)), 3));
      g.setIndex(new THREE.BufferAttribute(new Uint32Array(decodeBytes(shape.indices)), 1));
      g.computeVertexNormals();
      return g;
    }
    default:
      throw new Error('unknown shape type ' + shape.type);
  }
}

function wheelMarker(shape) {
  // a disc on the wheel axis with a bar across it, so that its spin shows
  const group = new THREE.Group();
  const turn = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 1, 0), new THREE.Vector3(...shape.axis));
  const disc = new THREE.Mesh(
    new THREE.CylinderGeometry(shape.radius, shape.radius, shape.length, 32),
    new THREE.MeshStandardMaterial({ color: 0xd08020, metalness: 0.2, roughness: 0.6 }),
  );
  const bar = new THREE.Mesh(
    new THREE.BoxGeometry(2 * shape.radius, 1.4 * shape.length, 0.3 * shape.radius),
    new THREE.MeshStandardMaterial({ color: 0x202020 }),
  );
  for (const m of [disc, bar]) {
    m.quaternion.copy(turn);
    group.add(m);
  }
  return group;
}

function shapeObject(shape) {
  if (shape.type === 'wheel') return wheelMarker(shape);
  const base = shape.body === 1;
  const color = shape.color ? new THREE.Color(shape.color[0], shape.color[1], shape.color[2]) : null;
  const material = new THREE.MeshStandardMaterial({
    color: color || (base ? 0xb8c4d0 : BODY_COLORS[(shape.body - 2) % BODY_COLORS.length]),
    metalness: 0.1,
    roughness: 0.65,
    transparent: base,
    opacity: base ? 0.28 : 1.0,
    depthWrite: !base,
  });
  const geometry = shapeGeometry(shape);
  const mesh = new THREE.Mesh(geometry, material);
  if (!base) return mesh;
  const group = new THREE.Group(); // the see-through base: its edges keep its outline readable
  group.add(mesh);
  group.add(new THREE.LineSegments(new THREE.EdgesGeometry(geometry), new THREE.LineBasicMaterial({ color: 0x56606a })));
  return group;
}

function buildScene() {
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x445566, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(5, -3, 8);
  scene.add(sun);
  const axes = new THREE.AxesHelper(0.6); // world frame at the system's centre of mass
  axes.renderOrder = 2;
  axes.material.depthTest = false;
  scene.add(axes);
  // a world-fixed grid below the robot: the base's rotation shows against it
  const grid = new THREE.GridHelper(GRID_SIZE, GRID_SIZE, 0xc3ccd4, 0xdfe4e9);
  grid.rotateX(Math.PI / 2);
  grid.position.z = -GRID_DEPTH;
  scene.add(grid);
  const objects = DATA.shapes.map((s) => {
    const obj = shapeObject(s);
    obj.matrixAutoUpdate = true;
    scene.add(obj);
    return obj;
  });
  return { scene, objects };
}

// ------------------------------------------------------------------ poses and values at a time

function frameAt(plan, t) {
  // index i and weight a with t between frames i and i + 1 (clamped at both ends)
  const ts = plan.t;
  if (t <= ts[0]) return { i: 0, a: 0 };
  const last = ts.length - 1;
  if (t >= ts[last]) return { i: last, a: 0 };
  let lo = 0;
  let hi = last;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t) lo = mid;
    else hi = mid;
  }
  return { i: lo, a: (t - ts[lo]) / (ts[lo + 1] - ts[lo]) };
}

const qa = new THREE.Quaternion();
const qb = new THREE.Quaternion();

function pose(plan, objects, t) {
  const { i, a } = frameAt(plan, t);
  const j = Math.min(i + 1, plan.t.length - 1);
  const m = plan.objects;
  const pu = plan.pos_unit;
  const qu = plan.quat_unit;
  const P = plan.decoded;
  for (let k = 0; k < m; k++) {
    const o0 = (i * m + k) * 7;
    const o1 = (j * m + k) * 7;
    const obj = objects[k];
    obj.position.set(
      pu * (P[o0] + a * (P[o1] - P[o0])),
      pu * (P[o0 + 1] + a * (P[o1 + 1] - P[o0 + 1])),
      pu * (P[o0 + 2] + a * (P[o1 + 2] - P[o0 + 2])),
    );
    qa.set(qu * P[o0 + 3], qu * P[o0 + 4], qu * P[o0 + 5], qu * P[o0 + 6]).normalize();
    qb.set(qu * P[o1 + 3], qu * P[o1 + 4], qu * P[o1 + 5], qu * P[o1 + 6]).normalize();
    obj.quaternion.slerpQuaternions(qa, qb, a);
  }
}

function lerp(values, i, a) {
  const j = Math.min(i + 1, values.length - 1);
  if (values[i] === null || values[j] === null) return null;
  if (Array.isArray(values[i])) return values[i].map((v, k) => v + a * (values[j][k] - v));
  return values[i] + a * (values[j] - values[i]);
}

function phaseAt(plan, t) {
  return plan.phases.find((p) => t >= p.t0 - 1e-9 && t <= p.t1 + 1e-9) || null;
}

function infoRows(plan, t) {
  const { i, a } = frameAt(plan, t);
  const near = a < 0.5 ? i : Math.min(i + 1, plan.t.length - 1);
  const rows = [];
  const end = plan.t[plan.t.length - 1];
  const phase = phaseAt(plan, Math.min(t, end));
  rows.push(['phase', phase ? phase.name + (phase.reactionless ? ' (reactionless)' : '') : t > end ? 'ended' : '-']);
  const d = lerp(plan.clearance, i, a);
  const pair = DATA.pairs[plan.pair[near]];
  const low = d !== null && d < DATA.clearance_limit;
  rows.push(['clearance', d === null ? '-' : d.toFixed(3) + ' m', low]);
  rows.push(['pair', pair ? pair.join('-') : '-']);
  const dev = lerp(plan.dev, i, a);
  ['roll', 'pitch', 'yaw'].forEach((name, k) => rows.push([name + ' dev', dev[k].toFixed(3) + ' deg']));
  if (plan.wheel_rpm) {
    const rpm = lerp(plan.wheel_rpm, i, a);
    DATA.wheels.forEach((name, k) => rows.push([name, rpm[k].toFixed(0) + ' rpm']));
  }
  rows.push(['min clear.', plan.minText]);
  return rows;
}

// ------------------------------------------------------------------ page

function buildPanels(views) {
  return PLANS.map((plan) => {
    plan.decoded = decodeInt16(plan.pose);
    const finite = plan.clearance.map((d, k) => [d, k]).filter((x) => x[0] !== null);
    const worst = finite.reduce((w, x) => (x[0] < w[0] ? x : w), [Infinity, -1]);
    plan.minText = worst[1] < 0 ? '-' : worst[0].toFixed(3) + ' m at ' + plan.t[worst[1]].toFixed(1) + ' s';
    const panel = element('div', { class: 'panel', 'data-planner': plan.planner }, views);
    const head = element('div', { class: 'head' }, panel);
    element('b', {}, head, plan.planner);
    head.appendChild(document.createTextNode(' (' + plan.mode + '), valid: '));
    const valid = element('span', { class: plan.valid.startsWith('NO') ? 'bad' : '' }, head, plan.valid);
    if (plan.violations.length) valid.title = plan.violations.join('\n');
    const vp = element('div', { class: 'vp' }, panel);
    const info = element('div', { class: 'info' }, panel);
    return { plan, vp, table: element('table', {}, info) };
  });
}

function buildControls(box, onTime) {
  const buttons = element('div', { class: 'buttons' }, box);
  const play = element('button', { id: 'play' }, buttons, 'pause');
  const speedButtons = SPEEDS.map((s) => element('button', { 'data-speed': String(s) }, buttons, s + 'x'));
  const clock = element('span', { id: 'clock' }, buttons);
  const legend = element('span', {}, buttons);
  element('span', { class: 'swatch rl' }, legend);
  legend.appendChild(document.createTextNode('reactionless phase'));
  element('span', { class: 'swatch conv' }, legend);
  legend.appendChild(document.createTextNode('conventional phase'));
  element('label', { for: 'slider' }, box, 't [s]');
  const slider = element('input', { id: 'slider', type: 'range', min: '0', max: String(T_END), step: '0.01', value: '0' }, box);
  slider.addEventListener('input', () => onTime(parseFloat(slider.value), true));
  const cursors = PLANS.map((plan) => {
    element('span', {}, box, plan.planner);
    const bar = element('div', { class: 'timeline', title: 'click to seek' }, box);
    for (const ph of plan.phases) {
      const left = (100 * ph.t0) / T_END;
      const width = (100 * (ph.t1 - ph.t0)) / T_END;
      element('div', { class: 'phase ' + (ph.reactionless ? 'rl' : 'conv'), style: `left:${left}%;width:${width}%`, title: ph.name }, bar);
    }
    bar.addEventListener('click', (e) => {
      const r = bar.getBoundingClientRect();
      onTime((T_END * (e.clientX - r.left)) / r.width, true);
    });
    return element('div', { class: 'cursor' }, bar);
  });
  play.addEventListener('click', () => setPlaying(!state.playing));
  speedButtons.forEach((b) => b.addEventListener('click', () => setSpeed(parseFloat(b.dataset.speed))));
  return { play, speedButtons, clock, slider, cursors };
}

const { scene, objects } = buildScene();
const canvas = document.getElementById('gl');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.setClearColor(0xf4f6f8, 1);
const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
camera.up.set(0, 0, 1);
const panels = buildPanels(document.getElementById('views'));
const controls = buildControls(document.getElementById('controls'), setTime);
let pending = false;

function shapeRadius(shape) {
  if (shape.type === 'box') return 0.5 * Math.hypot(...shape.size);
  if (shape.type === 'sphere' || shape.type === 'mesh') return shape.radius;
  return Math.hypot(shape.radius, 0.5 * shape.length) + (shape.type === 'capsule' ? shape.radius : 0);
}

function frameScene() {
  // look at the middle of the arm's sweep over every plan, from far enough to see all of it
  // (the base, much larger, is context and may be cut)
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  const radii = DATA.shapes.map(shapeRadius);
  const arm = DATA.shapes.map((s) => s.body !== 1 && s.type !== 'wheel');
  if (!arm.some(Boolean)) arm.fill(true);
  for (const plan of PLANS) {
    const P = plan.decoded;
    for (let o = 0; o < P.length; o += 7) {
      const k = (o / 7) % plan.objects;
      if (!arm[k]) continue;
      const r = radii[k];
      for (let c = 0; c < 3; c++) {
        lo[c] = Math.min(lo[c], plan.pos_unit * P[o + c] - r);
        hi[c] = Math.max(hi[c], plan.pos_unit * P[o + c] + r);
      }
    }
  }
  state.target = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  const radius = Math.max(0.5, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  state.distance = (0.85 * radius) / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2));
}

function placeCamera() {
  const ce = Math.cos(state.elevation);
  camera.position.set(
    state.target.x + state.distance * ce * Math.cos(state.azimuth),
    state.target.y + state.distance * ce * Math.sin(state.azimuth),
    state.target.z + state.distance * Math.sin(state.elevation),
  );
  camera.lookAt(state.target);
}

function render() {
  pending = false;
  const box = canvas.getBoundingClientRect();
  const w = Math.round(box.width);
  const h = Math.round(box.height);
  const size = renderer.getSize(new THREE.Vector2());
  if (size.x !== w || size.y !== h) renderer.setSize(w, h, false);
  renderer.setScissorTest(false);
  renderer.clear();
  renderer.setScissorTest(true);
  placeCamera();
  for (const p of panels) {
    const r = p.vp.getBoundingClientRect();
    p.vp.dataset.rect = [r.left, r.top, r.width, r.height].map(Math.round).join(','); // page pixels, for tests
    const x = r.left - box.left;
    const y = box.bottom - r.bottom;
    renderer.setViewport(x, y, r.width, r.height);
    renderer.setScissor(x, y, r.width, r.height);
    camera.aspect = r.width / Math.max(r.height, 1);
    camera.updateProjectionMatrix();
    pose(p.plan, objects, state.t);
    renderer.render(scene, camera);
  }
  updateText();
}

function updateText() {
  controls.clock.textContent = `t = ${state.t.toFixed(2)} s / ${T_END.toFixed(2)} s`;
  controls.slider.value = String(state.t);
  controls.cursors.forEach((c) => (c.style.left = `calc(${(100 * state.t) / T_END}% - 1px)`));
  for (const p of panels) {
    p.table.replaceChildren();
    for (const [k, v, low] of infoRows(p.plan, state.t)) {
      const tr = element('tr', {}, p.table);
      element('td', {}, tr, k);
      element('td', { class: (k === 'phase' ? 'text' : 'v') + (low ? ' low' : '') }, tr, v);
    }
  }
}

function requestRender() {
  if (!pending) {
    pending = true;
    requestAnimationFrame(render);
  }
}

function setTime(t, pause) {
  state.t = Math.min(Math.max(t, 0), T_END);
  if (pause) setPlaying(false);
  requestRender();
}

function setPlaying(on) {
  if (on && state.t >= T_END) state.t = 0;
  state.playing = on;
  state.last = null;
  controls.play.textContent = on ? 'pause' : 'play';
  if (on) requestAnimationFrame(tick);
}

function setSpeed(s) {
  state.speed = s;
  controls.speedButtons.forEach((b) => b.classList.toggle('on', parseFloat(b.dataset.speed) === s));
}

function tick(now) {
  if (!state.playing) return;
  if (state.last !== null) state.t += ((now - state.last) / 1000) * state.speed;
  state.last = now;
  if (state.t >= T_END) {
    state.t = T_END;
    setPlaying(false);
  }
  render();
  if (state.playing) requestAnimationFrame(tick);
}

function readHash() {
  // #t=SECONDS shows that time, paused; #speed=S sets the speed (e.g. #t=5&speed=2)
  const params = new URLSearchParams(location.hash.replace(/^#/, ''));
  if (params.has('speed') && SPEEDS.includes(parseFloat(params.get('speed')))) setSpeed(parseFloat(params.get('speed')));
  if (params.has('t') && Number.isFinite(parseFloat(params.get('t')))) {
    setPlaying(false);
    state.t = Math.min(Math.max(parseFloat(params.get('t')), 0), T_END);
    return false;
  }
  return true;
}

function bindCamera() {
  let drag = null;
  for (const p of panels) {
    p.vp.addEventListener('pointerdown', (e) => {
      drag = { x: e.clientX, y: e.clientY };
      p.vp.setPointerCapture(e.pointerId);
    });
    p.vp.addEventListener('pointermove', (e) => {
      if (!drag) return;
      state.azimuth -= 0.008 * (e.clientX - drag.x);
      state.elevation = Math.min(1.5, Math.max(-1.5, state.elevation + 0.008 * (e.clientY - drag.y)));
      drag = { x: e.clientX, y: e.clientY };
      requestRender();
    });
    p.vp.addEventListener('pointerup', () => (drag = null));
    p.vp.addEventListener('wheel', (e) => {
      e.preventDefault();
      state.distance = Math.min(60, Math.max(1, state.distance * Math.exp(0.001 * e.deltaY)));
      requestRender();
    });
  }
}

const sub = [`${DATA.robot}: ${PLANS.length} plan(s) on one time line`, 'origin: the system centre of mass'];
if (DATA.skipped.length) sub.push(`not drawn (no geometry to draw): ${DATA.skipped.join(', ')}`);
document.getElementById('subtitle').textContent = sub.join('; ');
(window.__earlyErrors || []).forEach((e) => window.__showError(e));
frameScene();
bindCamera();
setSpeed(1);
const autoplay = readHash();
window.addEventListener('hashchange', () => {
  readHash();
  requestRender();
});
window.addEventListener('resize', requestRender);
render();
document.body.setAttribute('data-ready', '1');
document.body.setAttribute('data-window', window.innerWidth + 'x' + window.innerHeight);
document.body.setAttribute('data-open-ms', performance.now().toFixed(1));
window.__view = { state, setTime, render };
setPlaying(autoplay);
