// Loads a clip.glb with three.js's GLTFLoader, as a page does (the preview page's npm three and Google's
// draco3d, pinned by web/package-lock.json, installed into web/node_modules by scripts/setup.sh), then plays
// its animation with an AnimationMixer. `node three_load.mjs NODE_MODULES FILE FRAMES FPS` (NODE_MODULES:
// that folder) prints one JSON line and exits 1 if anything is wrong:
// - the scene is the node "clip" with FRAMES child meshes, each with an index, positions and normals
//   decoded by draco3d (through a DRACOLoader whose decoding runs in this process: a browser's runs in
//   workers, which Node does not have) or read plain, every position inside its accessor's bounds;
// - one animation of FRAMES tracks lasting FRAMES / FPS seconds; at the middle of every frame's time
//   exactly that frame's node has a non-zero scale.
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";
import path from "node:path";
import { pathToFileURL } from "node:url";

const [nodeModules, file, framesArg, fpsArg] = process.argv.slice(2);
const from = (p) => import(pathToFileURL(path.join(path.resolve(nodeModules), p)).href);
// The files three's package.json exports for "three" and "three/addons/..." (the addons import "three"
// themselves and get this same module).
const THREE = await from("three/build/three.module.js");
const { DRACOLoader } = await from("three/examples/jsm/loaders/DRACOLoader.js");
const { GLTFLoader } = await from("three/examples/jsm/loaders/GLTFLoader.js");
const draco3d = createRequire(path.join(path.resolve(nodeModules), "index.js"))("draco3d");

class InProcessDracoLoader extends DRACOLoader {
  constructor(draco) {
    super();
    this.draco = draco;
  }

  // Replaces the worker round trip of DRACOLoader.decodeGeometry; the geometry is built by the loader's own
  // _createGeometry, as for a worker's answer. essgraph writes float32 POSITION and NORMAL only.
  decodeGeometry(buffer, taskConfig) {
    const draco = this.draco;
    const decoder = new draco.Decoder();
    const mesh = new draco.Mesh();
    try {
      const array = new Int8Array(buffer);
      const status = decoder.DecodeArrayToMesh(array, array.byteLength, mesh);
      if (!status.ok() || mesh.ptr === 0) throw new Error("draco3d: " + status.error_msg());
      const geometry = { index: null, attributes: [] };
      for (const name in taskConfig.attributeIDs) {
        if (taskConfig.attributeTypes[name] !== "Float32Array") throw new Error(`unexpected type of ${name}`);
        const attribute = decoder.GetAttributeByUniqueId(mesh, taskConfig.attributeIDs[name]);
        if (attribute.ptr === 0) throw new Error(`no Draco attribute ${taskConfig.attributeIDs[name]} (${name})`);
        const itemSize = attribute.num_components();
        const n = mesh.num_points() * itemSize;
        const ptr = draco._malloc(n * 4);
        decoder.GetAttributeDataArrayForAllPoints(mesh, attribute, draco.DT_FLOAT32, n * 4, ptr);
        const values = new Float32Array(draco.HEAPF32.buffer, ptr, n).slice();
        draco._free(ptr);
        geometry.attributes.push({ name, array: values, itemSize, stride: itemSize });
      }
      const indices = mesh.num_faces() * 3;
      const ptr = draco._malloc(indices * 4);
      decoder.GetTrianglesUInt32Array(mesh, indices * 4, ptr);
      geometry.index = { array: new Uint32Array(draco.HEAPF32.buffer, ptr, indices).slice() };
      draco._free(ptr);
      return Promise.resolve(this._createGeometry(geometry));
    } catch (e) {
      return Promise.reject(e);
    } finally {
      draco.destroy(mesh);
      draco.destroy(decoder);
    }
  }
}

const frames = Number(framesArg), fps = Number(fpsArg);
const problems = [];
const check = (ok, what) => {
  if (!ok && problems.length < 20) problems.push(what);
};

const bytes = await readFile(file);
const draco = await draco3d.createDecoderModule({});
const loader = new GLTFLoader().setDRACOLoader(new InProcessDracoLoader(draco));
const t0 = performance.now();
const gltf = await loader.parseAsync(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), "");
const loadMs = performance.now() - t0;

const root = gltf.scene.getObjectByName("clip");
check(root !== undefined, "no node named clip");
const nodes = root ? root.children : [];
check(nodes.length === frames, `${nodes.length} frame nodes, expected ${frames}`);
let vertices = 0, triangles = 0;
nodes.forEach((node, k) => {
  check(node.isMesh, `frame node ${k} is not a mesh`);
  if (!node.isMesh) return;
  const g = node.geometry;
  check(g.index !== null && g.index.count % 3 === 0, `frame ${k}: no triangle index`);
  check(g.attributes.position && g.attributes.normal, `frame ${k}: no positions or normals`);
  if (!g.index || !g.attributes.position || !g.attributes.normal) return;
  const pos = g.attributes.position;
  vertices = Math.max(vertices, pos.count);
  triangles = Math.max(triangles, g.index.count / 3);
  for (let i = 0; i < g.index.count; ++i) check(g.index.getX(i) < pos.count, `frame ${k}: index ${i} out of range`);
  // The loader sets the bounding box from the accessor's min / max: the decoded positions must lie in it.
  const box = g.boundingBox ?? new THREE.Box3().setFromBufferAttribute(pos);
  const p = new THREE.Vector3();
  for (let i = 0; i < pos.count; ++i) check(box.containsPoint(p.fromBufferAttribute(pos, i)), `frame ${k}: point ${i} outside the accessor's bounds`);
  check(node.material && node.material.isMeshStandardMaterial, `frame ${k}: not a standard (PBR) material`);
});

check(gltf.animations.length === 1, `${gltf.animations.length} animations`);
const clip = gltf.animations[0];
let steps = 0;
if (clip) {
  check(clip.tracks.length === frames, `${clip.tracks.length} tracks, expected ${frames}`);
  check(Math.abs(clip.duration - frames / fps) < 1e-4, `duration ${clip.duration} s, expected ${frames / fps}`);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(clip).play();
  let now = 0;
  for (let k = 0; k < frames; ++k) {
    const t = (k + 0.5) / fps;
    mixer.update(t - now);
    now = t;
    const shown = nodes.flatMap((n, i) => (n.scale.x !== 0 ? [i] : []));
    check(shown.length === 1 && shown[0] === k, `at ${t.toFixed(4)} s the nodes shown are [${shown.slice(0, 5)}], expected [${k}]`);
    if (shown.length === 1 && shown[0] === k) ++steps;
  }
}

console.log(JSON.stringify({ file, three: THREE.REVISION, load_ms: loadMs, frames: nodes.length, vertices, triangles,
                             animations: gltf.animations.length, duration_s: clip ? clip.duration : null,
                             frames_shown_alone: steps, problems }));
process.exit(problems.length ? 1 : 0);
