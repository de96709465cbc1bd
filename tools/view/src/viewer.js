// The browser side of `graspsynth view` (crates/graspsynth/src/view.rs).
// Reads the page's embedded JSON (<script id="graspsynth-data">, format
// graspsynth.view/1): the table's grasps with, per spatial grasp, the .glb
// scene written by `render --scene` (base64; one glTF scene per object
// pose), per planar grasp the SVG of `render --svg`. Draws the selected
// grasp with three.js (orbit with the mouse), a pose slider switches the
// glTF scene, and the side panel lists the grasp's numbers.
// Built into crates/graspsynth/vendor/view.min.js by tools/view/build.sh.
import {
  WebGLRenderer, Scene, PerspectiveCamera, HemisphereLight, DirectionalLight,
  Box3, Vector3, Color, SRGBColorSpace, NoToneMapping,
} from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('graspsynth-data').textContent);
const $ = (id) => document.getElementById(id);
const fmt = (x, d = 4) => (typeof x === 'number' ? x.toFixed(d) : String(x));
const vec = (v, d = 4) => '[' + v.map((x) => fmt(x, d)).join(', ') + ']';
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[c]));

const state = { grasp: 0, pose: 0, gltf: [], view: null, fatal: null };

function status(text, isError) {
  const s = $('status');
  s.textContent = text;
  s.className = isError ? 'error' : '';
}

function b64ToBuffer(b64) {
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out.buffer;
}

// ---------- side panel ----------

function header() {
  const t = data.table;
  $('title').textContent = `${t.task_name} (${t.mode})`;
  const w = t.warnings.length ? `<div class="warn">${t.warnings.length} warning(s) in table.json</div>` : '';
  $('meta').innerHTML =
    `<div>${esc(data.source)}</div>` +
    `<div>method ${esc(t.method)}, mu = ${fmt(t.mu, 3)}, ${t.grasps.length} of K = ${t.top_k} grasps</div>` +
    `<div>${esc(t.tool)}</div>` + w;
  const legend = data.legend.map((l) =>
    `<span class="sw"><i style="background:${l.color}"></i>${esc(l.label)}</span>`).join(' ');
  $('legend').innerHTML = legend;
  const list = $('grasps');
  list.innerHTML = '';
  t.grasps.forEach((g, i) => {
    const b = document.createElement('button');
    b.textContent = `#${g.rank}  rho = ${fmt(g.rho, 6)} N m`;
    b.onclick = () => selectGrasp(i);
    b.id = `grasp-${i}`;
    list.appendChild(b);
  });
}

function graspNumbers() {
  const t = data.table;
  const g = t.grasps[state.grasp];
  const extra = data.grasps[state.grasp];
  const bj = extra.binding_joints;
  const rows = t.joints.map((j, k) =>
    `<tr${bj.includes(k) ? ' class="bind"' : ''}><td>${esc(j)}</td><td>${fmt(g.worst_torque[k], 6)}</td></tr>`).join('');
  const a = g.approach
    ? `<tr><th>approach</th><td>direction ${vec(g.approach.direction, 3)}, standoff ${fmt(g.approach.standoff, 4)} m, roll ${fmt(g.approach.roll, 4)} rad</td></tr>`
    : '';
  $('numbers').innerHTML =
    `<table class="kv">` +
    `<tr><th>rank</th><td>${g.rank}</td></tr>` +
    `<tr><th>rho</th><td>${fmt(g.rho, 6)} N m (worst peak joint torque)</td></tr>` +
    `<tr><th>binding joint${bj.length > 1 ? 's' : ''}</th><td>${bj.length ? bj.map((k) => esc(t.joints[k])).join(', ') : '-'}</td></tr>` +
    `<tr><th>binding vertex</th><td>pose ${g.binding.pose}, acceleration vertex ${g.binding.acc}, force vertex ${g.binding.force}</td></tr>` +
    `<tr><th>r_dd</th><td>${vec(g.binding.r_dd, 3)} (m/s^2, rad/s^2)</td></tr>` +
    `<tr><th>w_d</th><td>${vec(g.binding.w_d, 3)} (N, N m)</td></tr>` +
    `<tr><th>palm pose</th><td>#${g.base_index} ${vec(g.base, 4)}</td></tr>` + a +
    `<tr><th>contacts/finger</th><td>${vec(g.contacts_per_finger, 0)}${g.enveloping ? ' (enveloping)' : ''}</td></tr>` +
    `<tr><th>same grasp</th><td>${g.same_grasp} candidate(s)</td></tr>` +
    `</table>` +
    `<h3>worst |tau| per joint (N m)</h3><table class="grid"><tr><th>joint</th><th>|tau|max</th></tr>${rows}</table>`;
}

function poseNumbers() {
  const t = data.table;
  const g = t.grasps[state.grasp];
  const p = g.poses[state.pose];
  $('pose-label').textContent =
    `pose ${p.pose} of ${g.poses.length - 1}${p.pose === 0 ? ' (B_r)' : ''}${p.pose === g.binding.pose ? ' (binding)' : ''}`;
  const contacts = p.contacts.map((c, i) =>
    `<tr><td>${i}</td><td>${esc(c.finger)}</td><td>${esc(c.link)}</td><td>${esc(c.kind)}</td>` +
    `<td>${vec(c.p_w, 4)}</td><td>${vec(c.n_w, 3)}</td></tr>`).join('');
  const q = t.joints.map((j, k) => `${esc(j)} = ${fmt(p.q[k], 4)}`).join(', ');
  $('pose-numbers').innerHTML =
    `<div>object pose ${vec(p.object, 4)}</div>` +
    `<h3>contacts (W, m)</h3><table class="grid"><tr><th>#</th><th>finger</th><th>link</th><th>kind</th><th>p_W</th><th>n_W (into the object)</th></tr>${contacts}</table>` +
    `<h3>q (rad / m)</h3><div class="q">${q}</div>`;
}

// ---------- 3D view ----------

function makeView() {
  const canvas = $('canvas');
  let renderer;
  try {
    renderer = new WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    state.fatal = 'WebGL is not available in this browser (' + e.message + '): the 3D view cannot be drawn; the numbers are on the left.';
    status(state.fatal, true);
    return null;
  }
  renderer.outputColorSpace = SRGBColorSpace;
  renderer.toneMapping = NoToneMapping;
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new Scene();
  scene.background = new Color(0xf2f2f2);
  const camera = new PerspectiveCamera(35, 1, 1e-4, 100);
  camera.up.set(0, 0, 1); // W is z up
  scene.add(new HemisphereLight(0xffffff, 0x888888, 2.0));
  const sun = new DirectionalLight(0xffffff, 1.5);
  camera.add(sun); // a head light: every face the camera sees is lit
  sun.position.set(0.3, 0.5, 1);
  scene.add(camera);
  const controls = new OrbitControls(camera, canvas);
  const view = { renderer, scene, camera, controls, root: null };
  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);
  const resize = () => {
    const r = canvas.parentElement.getBoundingClientRect();
    renderer.setSize(r.width, r.height, false);
    camera.aspect = r.width / Math.max(1, r.height);
    camera.updateProjectionMatrix();
    render();
  };
  window.addEventListener('resize', resize);
  view.render = render;
  view.resize = resize;
  return view;
}

// Frame the scene: look at its centre from the side of the line from the
// object to the palm, a little from the object's side and from above, so
// that the palm does not hide the object (drawn translucent).
function frame(view, root) {
  const all = new Box3().setFromObject(root);
  const obj = new Box3();
  const palm = new Box3();
  root.traverse((n) => {
    if (!n.isMesh) return;
    // GLTFLoader makes names unique ('object' becomes 'object_1', ...).
    if (/^object(_\d+)?$/.test(n.name)) obj.expandByObject(n);
    else if (n.name.startsWith('palm_')) palm.expandByObject(n);
  });
  const c = all.getCenter(new Vector3());
  const r = Math.max(all.getSize(new Vector3()).length() / 2, 1e-3);
  const up = new Vector3(0, 0, 1);
  let dir = new Vector3(1, -1, 0.6);
  if (!obj.isEmpty() && !palm.isEmpty()) {
    const v = palm.getCenter(new Vector3()).sub(obj.getCenter(new Vector3()));
    const side = new Vector3().crossVectors(v, up);
    if (side.length() > 1e-3 * v.length() && v.length() > 0) {
      dir = side.normalize().addScaledVector(up, 0.5).addScaledVector(v.normalize(), -0.6);
    }
  }
  dir.normalize();
  const d = r / Math.sin((view.camera.fov * Math.PI) / 360) * 1.05;
  view.camera.position.copy(c).addScaledVector(dir, d);
  view.camera.near = d / 100;
  view.camera.far = d * 100;
  view.camera.updateProjectionMatrix();
  view.controls.target.copy(c);
  view.controls.update();
}

// Where the page is: the body's data-grasp (rank), data-pose and, when the
// 3D view is drawn, data-scene (the glTF scene's name, pose_<I>); the URL
// hash #grasp=<rank>&pose=<I> (a link opens the same view).
function mark() {
  const g = data.table.grasps[state.grasp];
  document.body.dataset.grasp = String(g.rank);
  document.body.dataset.pose = String(state.pose);
  try {
    history.replaceState(null, '', `#grasp=${g.rank}&pose=${state.pose}`);
  } catch (e) {
    // some browsers refuse history changes on file:// pages; the hash is a convenience
  }
}

function showPose(reframe) {
  const view = state.view;
  poseNumbers();
  mark();
  if (!view) return;
  const gltf = state.gltf[state.grasp];
  if (!gltf) return;
  if (view.root) view.scene.remove(view.root);
  view.root = gltf.scenes[Math.min(state.pose, gltf.scenes.length - 1)];
  view.scene.add(view.root);
  document.body.dataset.scene = view.root.name;
  if (reframe) frame(view, view.root);
  view.render();
}

function loadGrasp(i) {
  if (state.gltf[i]) return Promise.resolve(state.gltf[i]);
  const b64 = data.grasps[i].glb;
  return new Promise((resolve, reject) => {
    new GLTFLoader().parse(b64ToBuffer(b64), '', (gltf) => {
      state.gltf[i] = gltf;
      resolve(gltf);
    }, reject);
  });
}

// Select grasp i (index into the table's grasps) at object pose `pose`
// (default: its binding pose).
function selectGrasp(i, pose) {
  state.grasp = i;
  const t = data.table;
  const g = t.grasps[i];
  document.querySelectorAll('#grasps button').forEach((b, k) => b.classList.toggle('on', k === i));
  const slider = $('pose');
  slider.max = String(g.poses.length - 1);
  const p = Number.isInteger(pose) && pose >= 0 && pose < g.poses.length ? pose : g.binding.pose;
  state.pose = Math.min(p, g.poses.length - 1);
  slider.value = String(state.pose);
  graspNumbers();
  if (t.mode === 'planar') {
    $('svg').innerHTML = data.grasps[i].svg;
    status('');
    showPose(false);
    document.body.dataset.ready = '1';
    return Promise.resolve();
  }
  if (!state.view) {
    showPose(false);
    status(state.fatal || 'no 3D view', true);
    document.body.dataset.ready = '1';
    return Promise.resolve();
  }
  status('loading the scene of grasp #' + g.rank + ' ...');
  return loadGrasp(i).then(() => {
    status('');
    showPose(true);
    document.body.dataset.ready = '1';
  }, (e) => status('cannot read the scene of grasp #' + g.rank + ': ' + e, true));
}

// The grasp (index) and pose asked for by the URL hash #grasp=<rank>&pose=<I>.
function fromHash() {
  const h = new URLSearchParams(location.hash.replace(/^#/, ''));
  const rank = Number(h.get('grasp'));
  const i = data.table.grasps.findIndex((g) => g.rank === rank);
  const pose = h.has('pose') ? Number(h.get('pose')) : undefined;
  return { grasp: i >= 0 ? i : 0, pose };
}

function main() {
  header();
  const planar = data.table.mode === 'planar';
  document.body.classList.add(planar ? 'planar' : 'spatial');
  if (data.table.grasps.length === 0) {
    status('The table is empty: no grasp to show (see `graspsynth solve` stderr or table.json for why).', true);
    document.body.dataset.ready = '1';
    return;
  }
  if (!planar) {
    state.view = makeView();
    if (state.view) state.view.resize();
  }
  $('pose').addEventListener('input', (e) => {
    state.pose = Number(e.target.value);
    showPose(false);
  });
  const h = fromHash();
  selectGrasp(h.grasp, h.pose);
}

main();
