// essgraph's preview page: pick a dataset, draw a path on the floor, watch the character stream in.
// It speaks gRPC-Web (grpcweb.js) to the page's own origin, or to ?api=URL (Envoy in a cluster), and
// decodes frames with Google's Draco decoder (WASM) as the C++ client does (frames.js).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';
import { call } from './grpcweb.js';
import { FrameDecoder } from './frames.js';
import { pathConstraint } from './path.js';

const params = new URLSearchParams(location.search);
const API = params.get('api') ?? '';  // gRPC-Web base URL; '' = this origin (essgraph-web)
const TOKEN = params.get('token') ?? '';
const SVC = '/essgraph.v1.EssGraph/';
const $ = (id) => document.getElementById(id);

const state = {
  datasets: [], dataset: null,
  path: [], labels: [],              // waypoints [x, z]; labels[i]: behaviour of the stretch ending at point i
  header: null, raw: [], frames: [], bytes: 0, trajectory: [], planned: 0, complete: false, figures: {},
  shown: -1, playing: true, playStart: 0, dropped: 0, lastShownAt: 0,
  goAt: 0, ttffMs: null, shownTimes: [], status: 'idle', error: null, abort: null,
};
let types, draco, scene, camera, renderer, controls, mesh, pathLine, followedLine, markers;
let glb = null;  // a .glb clip opened in the page: { root, mixer, clock }
// One material for every stream, its shaders compiled at start (initScene), not on the first frame.
const material = new THREE.MeshStandardMaterial({ color: 0xc9ccd3, roughness: 0.7, metalness: 0.0 });

function metadata(dataset) {
  const h = { 'x-essgraph-dataset': dataset };
  if (TOKEN) h.authorization = 'Bearer ' + TOKEN;
  return h;
}

async function unary(method, reqType, respType, req, dataset = '') {
  let out = null;
  await call(API, SVC + method, types[reqType].encode(types[reqType].create(req)).finish(),
             (b) => { out = types[respType].decode(b); }, { headers: metadata(dataset) });
  return out;
}

function showError(e) {
  state.error = String(e.message ?? e);
  $('error').textContent = state.error;
}

// --- scene --------------------------------------------------------------------------------------
function initScene() {
  renderer = new THREE.WebGLRenderer({ antialias: params.get('aa') === '1', preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.setSize(innerWidth, innerHeight);
  $('view').appendChild(renderer.domElement);
  scene = new THREE.Scene();
  scene.background = new THREE.Color(0x20232a);
  camera = new THREE.PerspectiveCamera(45, innerWidth / innerHeight, 0.05, 500);
  camera.position.set(4, 3.5, -4);
  controls = new OrbitControls(camera, renderer.domElement);
  controls.mouseButtons = { LEFT: null, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.ROTATE };
  controls.target.set(0, 0.9, 2);
  controls.update();
  scene.add(new THREE.HemisphereLight(0xdde8ff, 0x404040, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 2.2);
  sun.position.set(3, 8, -2);
  scene.add(sun);
  const grid = new THREE.GridHelper(40, 40, 0x8a8f99, 0x4a4f59);
  scene.add(grid);
  const lineMat = (color) => new THREE.LineBasicMaterial({ color });
  pathLine = new THREE.Line(new THREE.BufferGeometry(), lineMat(0x4fc3f7));
  followedLine = new THREE.Line(new THREE.BufferGeometry(), lineMat(0xff7043));
  markers = new THREE.Group();
  scene.add(pathLine, followedLine, markers);
  const warm = new THREE.Mesh(new THREE.BoxGeometry(0.01, 0.01, 0.01), material);
  scene.add(warm);
  renderer.compile(scene, camera);
  renderer.render(scene, camera);
  scene.remove(warm);
  addEventListener('resize', () => {
    camera.aspect = innerWidth / innerHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(innerWidth, innerHeight);
  });
  // A left click on the floor adds a waypoint.
  const ray = new THREE.Raycaster(), floor = new THREE.Plane(new THREE.Vector3(0, 1, 0), 0);
  renderer.domElement.addEventListener('pointerdown', (ev) => {
    if (ev.button !== 0) return;
    const r = renderer.domElement.getBoundingClientRect();
    ray.setFromCamera(new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1,
                                        -((ev.clientY - r.top) / r.height) * 2 + 1), camera);
    const hit = new THREE.Vector3();
    if (ray.ray.intersectPlane(floor, hit)) addWaypoint(hit.x, hit.z, $('label').value);
  });
}

function linePoints(line, xz, y) {
  const p = new Float32Array((xz.length / 2) * 3);
  for (let i = 0; i < xz.length / 2; ++i) p.set([xz[2 * i], y, xz[2 * i + 1]], 3 * i);
  line.geometry.dispose();
  line.geometry = new THREE.BufferGeometry();
  line.geometry.setAttribute('position', new THREE.BufferAttribute(p, 3));
}

function drawPath() {
  linePoints(pathLine, state.path.flat(), 0.02);
  markers.clear();
  for (const [x, z] of state.path) {
    const m = new THREE.Mesh(new THREE.SphereGeometry(0.06, 12, 8), new THREE.MeshBasicMaterial({ color: 0x4fc3f7 }));
    m.position.set(x, 0.03, z);
    markers.add(m);
  }
  $('go').disabled = state.path.length < 2 || !state.dataset;
}

function addWaypoint(x, z, label = '') {
  state.path.push([x, z]);
  state.labels.push(label);
  drawPath();
}

// --- the stream ----------------------------------------------------------------------------------
function resetStream() {
  Object.assign(state, { header: null, raw: [], frames: [], bytes: 0, trajectory: [], planned: 0, complete: false,
                         figures: {}, shown: -1, dropped: 0, ttffMs: null, shownTimes: [], error: null });
  $('error').textContent = '';
  if (glb) {
    scene.remove(glb.root);
    glb = null;
  }
  if (mesh) {
    scene.remove(mesh);
    mesh.geometry.dispose();
    mesh = null;
  }
  linePoints(followedLine, [], 0.03);
}

function onHeader(h) {
  state.header = h;
  state.headerMs = performance.now() - state.goAt;
  state.planned = h.plannedFrames || h.planFrames;
  state.complete = !h.live;
  state.trajectory = Array.from(h.rootTrajectoryXz);
  state.figures = h;
  state.decoder = new FrameDecoder(draco, h);
  const g = new THREE.BufferGeometry();
  g.setIndex(Array.from(h.triangles));
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(h.vertexCount * 3), 3));
  mesh = new THREE.Mesh(g, material);
  mesh.visible = false;
  scene.add(mesh);
  linePoints(followedLine, state.trajectory, 0.03);
}

function onUpdate(u) {
  state.planned = u.plannedFrames;
  state.complete = u.complete;
  state.trajectory.length = 2 * u.trajectoryFirst;
  state.trajectory.push(...u.rootTrajectoryXz);
  state.figures = u;
  linePoints(followedLine, state.trajectory, 0.03);
}

// Frames are decoded when they are needed, not as they arrive: a stream delivers frames far faster than
// 30 fps, and decoding each on arrival would hold the main thread for the whole burst, so the first frame
// would be drawn late and playback would stutter. tick() decodes what it shows plus a few milliseconds'
// worth ahead.
function onFrame(f) {
  state.raw.push(f);
  state.bytes += f.draco.length;
  if (state.raw.length === 1) {
    state.playStart = performance.now();
    state.firstFrameMs = state.playStart - state.goAt;
  }
}

/// Decodes received frames in order up to index i (the grid's deltas need their predecessors).
function decodeUpTo(i) {
  while (state.frames.length <= i && state.frames.length < state.raw.length) {
    const k = state.frames.length;
    state.frames.push(state.decoder.decode(state.raw[k]));
    state.raw[k] = null;  // the decoded positions replace the message
  }
}

async function go() {
  if (state.abort) state.abort.abort();
  resetStream();
  state.status = 'streaming';
  state.playing = true;
  $('play').textContent = 'pause';
  const req = { dataset: state.dataset.name, path: pathConstraint(state.path, state.labels), live: true };
  const bytes = types.SynthesizeRequest.encode(types.SynthesizeRequest.create(req)).finish();
  state.abort = new AbortController();
  state.goAt = performance.now();
  try {
    await call(API, SVC + 'Synthesize', bytes, (b) => {
      const m = types.SynthesizeResponse.decode(b);
      if (m.header) onHeader(m.header);
      else if (m.planUpdate) onUpdate(m.planUpdate);
      else if (m.frame) onFrame(m.frame);
    }, { headers: metadata(req.dataset), signal: state.abort.signal });
    state.status = 'done';
  } catch (e) {
    if (e.name === 'AbortError') return;
    state.status = 'failed';
    showError(e);
  }
}

// --- playback ------------------------------------------------------------------------------------
function show(i) {
  decodeUpTo(i);
  const pos = mesh.geometry.attributes.position;
  pos.array.set(state.frames[i]);
  pos.needsUpdate = true;
  mesh.geometry.computeVertexNormals();
  mesh.geometry.computeBoundingSphere();
  mesh.visible = true;
  if (i !== state.shown) {
    const now = performance.now();
    state.shownTimes.push(now);
    if (state.playing && state.shown >= 0 && i > state.shown + 1) state.dropped += i - state.shown - 1;
    state.shown = i;
    state.lastShownAt = now;
  }
  const c = mesh.geometry.boundingSphere.center;
  controls.target.lerp(new THREE.Vector3(c.x, 0.9, c.z), 0.1);
}

function tick() {
  requestAnimationFrame(tick);
  const n = state.raw.length;
  if (mesh && n > 0) {
    let i = state.shown;
    if (state.playing) {
      const fps = state.header.fps || 30;
      i = Math.min(n - 1, Math.floor(((performance.now() - state.playStart) * fps) / 1000));
      if (i < state.shown) i = state.shown;  // frames not here yet: hold the last one
    }
    if (i !== state.shown) {
      decodeUpTo(i);
      show(i);
    }
    const until = performance.now() + 4;  // decode ahead, a few milliseconds per tick
    while (state.frames.length < n && performance.now() < until) decodeUpTo(state.frames.length);
    $('scrub').max = String(n - 1);
    if (state.playing) $('scrub').value = String(state.shown);
  }
  if (glb) glb.mixer.update(glb.clock.getDelta());
  controls.update();
  const r0 = performance.now();
  renderer.render(scene, camera);
  state.renderMs = state.renderMs === undefined ? performance.now() - r0 : 0.9 * state.renderMs + 0.1 * (performance.now() - r0);
  if (state.ttffMs === null && state.shown >= 0) state.ttffMs = performance.now() - state.goAt;
  $('frameno').textContent = `${Math.max(0, state.shown)} / ${Math.max(0, n - 1)}`;
  overlay();
}

function overlay() {
  const t = performance.now();
  while (state.shownTimes.length && state.shownTimes[0] < t - 1000) state.shownTimes.shift();
  const f = state.figures || {};
  const n = state.raw.length;
  $('overlay').textContent = [
    `status          ${state.status}`,
    `first frame     ${state.ttffMs === null ? '-' : state.ttffMs.toFixed(0) + ' ms'}`,
    `frames/s shown  ${state.shownTimes.length}`,
    `frames          ${n} of ${state.planned}${state.complete ? '' : '+'}`,
    `bytes/frame     ${n ? Math.round(state.bytes / n) : '-'}`,
    `path error      ${f.pathErrorMeanM !== undefined ? f.pathErrorMeanM.toFixed(3) + ' m mean, ' + (f.pathErrorMaxM ?? 0).toFixed(2) + ' max' : '-'}`,
    `dropped         ${state.dropped}`,
  ].join('\n');
}

// --- .glb clips (essgraph-client synth --format glb) ----------------------------------------------
async function openGlb(buffer) {
  // clip.glb holds one Draco-compressed mesh per frame (KHR_draco_mesh_compression), shown in turn.
  const loader = new GLTFLoader().setDRACOLoader(new DRACOLoader().setDecoderPath('./vendor/draco-gltf/'))
                                 .setMeshoptDecoder(MeshoptDecoder);
  const gltf = await loader.parseAsync(buffer, './');
  if (glb) scene.remove(glb.root);
  const root = gltf.scene;
  let meshes = 0, morphTargets = 0;
  root.traverse((o) => {
    if (!o.isMesh) return;
    meshes += 1;
    morphTargets += Object.values(o.geometry.morphAttributes)[0]?.length ?? 0;
    if (!o.material || o.material.type === 'MeshStandardMaterial') o.material = material;
  });
  const mixer = new THREE.AnimationMixer(root);
  for (const clip of gltf.animations) mixer.clipAction(clip).play();
  glb = { root, mixer, clock: new THREE.Clock() };
  scene.add(root);
  if (mesh) mesh.visible = false;
  return { meshes, morphTargets, animations: gltf.animations.length,
           duration: Math.max(0, ...gltf.animations.map((a) => a.duration)) };
}

// --- start ---------------------------------------------------------------------------------------
async function init() {
  const text = await (await fetch('./essgraph.proto')).text();
  const root = protobuf.parse(text).root;
  types = {};
  for (const name of ['ListDatasetsRequest', 'ListDatasetsResponse', 'SynthesizeRequest', 'SynthesizeResponse'])
    types[name] = root.lookupType('essgraph.v1.' + name);
  draco = await DracoDecoderModule({ locateFile: (f) => './vendor/' + f });
  initScene();
  const list = await unary('ListDatasets', 'ListDatasetsRequest', 'ListDatasetsResponse', {});
  state.datasets = list.datasets;
  for (const d of list.datasets) $('dataset').add(new Option(`${d.name} (${d.frameCount} frames)`, d.name));
  const pick = () => {
    state.dataset = state.datasets.find((d) => d.name === $('dataset').value) ?? null;
    const labels = new Set();
    for (const c of state.dataset?.clips ?? []) for (const l of c.labels) labels.add(l);
    $('label').length = 1;
    for (const l of [...labels].sort()) $('label').add(new Option(l, l));
    drawPath();
  };
  $('dataset').addEventListener('change', pick);
  pick();
  $('go').addEventListener('click', go);
  $('glb').addEventListener('change', async () => {
    const f = $('glb').files[0];
    if (f) state.glbInfo = await openGlb(await f.arrayBuffer()).catch((e) => { showError(e); return null; });
  });
  $('clear').addEventListener('click', () => { state.path = []; state.labels = []; drawPath(); });
  $('play').addEventListener('click', () => {
    state.playing = !state.playing;
    $('play').textContent = state.playing ? 'pause' : 'play';
    if (state.playing) state.playStart = performance.now() - (Math.max(0, state.shown) * 1000) / (state.header?.fps || 30);
  });
  $('scrub').addEventListener('input', () => {
    state.playing = false;
    $('play').textContent = 'play';
    if (state.raw.length) show(Number($("scrub").value));
  });
  requestAnimationFrame(tick);
}

// What the tests (and a curious user in the console) can reach.
window.essgraph = {
  state,
  ready: init().catch((e) => { showError(e); console.error(e); throw e; }),
  /// Replaces the drawn path: points [[x, z], ...], labels per stretch (labels[i] for the stretch to point i).
  setPath(points, labels = []) {
    state.path = [];
    state.labels = [];
    points.forEach(([x, z], i) => addWaypoint(x, z, labels[i] ?? ''));
  },
  /// The rendered picture, averaged over cells of 8 x 8 pixels (grey levels), with the character or without.
  pixels({ hideMesh = false } = {}) {
    const was = mesh ? mesh.visible : false;
    if (mesh) mesh.visible = !hideMesh && was;
    renderer.render(scene, camera);
    const c = renderer.domElement, w = Math.floor(c.width / 8), h = Math.floor(c.height / 8);
    const ctx = Object.assign(document.createElement('canvas'), { width: w, height: h }).getContext('2d');
    ctx.drawImage(c, 0, 0, w, h);
    const d = ctx.getImageData(0, 0, w, h).data, out = [];
    for (let i = 0; i < d.length; i += 4) out.push(Math.round((d[i] + d[i + 1] + d[i + 2]) / 3));
    if (mesh) mesh.visible = was;
    return { w, h, cells: out };
  },
  /// Opens a .glb clip (bytes) in the scene and plays its animations; what it holds.
  openGlb,
  /// World positions of received frame i, as a plain array.
  positions: (i) => {
    decodeUpTo(i);
    return Array.from(state.frames[i] ?? []);
  },
  summary: () => ({
    status: state.status, error: state.error, frames: state.raw.length, planned: state.planned,
    complete: state.complete, ttffMs: state.ttffMs, bytes: state.bytes, dropped: state.dropped,
    shown: state.shown, fps: state.header?.fps, pathErrorMeanM: state.figures?.pathErrorMeanM,
    headerMs: state.headerMs, firstFrameMs: state.firstFrameMs, renderMs: state.renderMs,
  }),
};
