// Loads a GLB or glTF file with three.js's GLTFLoader (the three.js of the viewer's page),
// plays its first animation with an AnimationMixer at the given times, and prints, per time,
// the world position of every named node: {"times": [...], "poses": [{name: [x, y, z]}]}.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { samplePoses } from './sample.mjs';

// three.js's FileLoader (data: URI buffers) reports progress with the browser's ProgressEvent.
globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) {
    super(type);
    Object.assign(this, init);
  }
};

const here = path.dirname(fileURLToPath(import.meta.url));
const web = path.join(here, '../../../sinew-view/web/node_modules/three');
const THREE = await import(pathToFileURL(path.join(web, 'build/three.module.js')));
const { GLTFLoader } = await import(pathToFileURL(path.join(web, 'examples/jsm/loaders/GLTFLoader.js')));

const [file, animation, ...times] = process.argv.slice(2);
const bytes = await readFile(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
// Node has no image decoder: textures are left empty (they do not move nodes).
const loader = new GLTFLoader();
loader.register(() => ({ name: 'sinew_no_images', loadTexture: () => Promise.resolve(new THREE.Texture()) }));
const gltf = await new Promise((ok, fail) => loader.parse(buffer, '', ok, fail));
console.log(JSON.stringify(samplePoses(THREE, gltf, Number(animation), times.map(Number))));
