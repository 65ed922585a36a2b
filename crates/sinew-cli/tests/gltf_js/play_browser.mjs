// play.mjs in a real browser: Debian's headless Chromium (driven by the viewer's pinned
// playwright-core) loads each glTF/GLB file with three.js's GLTFLoader (the viewer's three.js,
// served from its node_modules) in a page, plays the given animation with an AnimationMixer at
// the given times and prints one JSON line per file, as play.mjs does:
// {"file", "duration", "tracks", "poses": [{name: [x, y, z]}]}.
//
// Usage: node play_browser.mjs FILE ANIMATION T1,T2,... [FILE ANIMATION TIMES ...]
// Exits non-zero on any failure (a load error, a page error, a missing animation).
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const web = path.join(here, '../../../sinew-view/web/node_modules');
// The viewer's tests' launcher (it imports playwright-core from the viewer's node_modules).
const { withChromium } = await import(pathToFileURL(path.join(here, '../../../sinew-view/web/test/page.mjs')));

const args = process.argv.slice(2);
if (args.length === 0 || args.length % 3 !== 0) {
  console.error('usage: node play_browser.mjs FILE ANIMATION T1,T2,... [...]');
  process.exit(2);
}
const jobs = [];
for (let i = 0; i < args.length; i += 3) {
  jobs.push({ file: args[i], animation: Number(args[i + 1]), times: args[i + 2].split(',').map(Number) });
}

// Pages and files come from an origin that only exists in this page's routes: three.js from
// the viewer's node_modules, sample.mjs from beside this script, file i (and the buffers beside
// it) under /file<i>/.
const origin = 'http://sinew.test';
const page_html = `<!doctype html><html><head><script type="importmap">
{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}
</script></head><body></body></html>`;
const types = { '.js': 'text/javascript', '.mjs': 'text/javascript', '.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json', '.bin': 'application/octet-stream', '.png': 'image/png', '.jpg': 'image/jpeg' };

async function serve(route) {
  const url = new URL(route.request().url());
  if (url.origin !== origin) return route.abort();
  const p = decodeURIComponent(url.pathname);
  let file;
  if (p === '/') return route.fulfill({ status: 200, contentType: 'text/html', body: page_html });
  if (p.startsWith('/three/')) file = path.join(web, 'three', p.slice('/three/'.length));
  if (p === '/sample.mjs') file = path.join(here, 'sample.mjs');
  const m = /^\/file(\d+)\/([^/]+)$/.exec(p);
  if (m && jobs[Number(m[1])]) file = path.join(path.dirname(jobs[Number(m[1])].file), m[2]);
  if (!file || file.split(path.sep).includes('..')) return route.fulfill({ status: 404, body: 'not found' });
  try {
    const body = await readFile(file);
    return route.fulfill({ status: 200, contentType: types[path.extname(file)] ?? 'application/octet-stream', body });
  } catch {
    return route.fulfill({ status: 404, body: 'not found' });
  }
}

try {
  await withChromium({ webgl: false, profile: 'sinew-gltf-chromium-' }, async (page, errors) => {
    await page.route('**/*', serve);
    await page.goto(`${origin}/`);
    for (const [i, job] of jobs.entries()) {
      const url = `${origin}/file${i}/${encodeURIComponent(path.basename(job.file))}`;
      const played = await page.evaluate(async ({ url, animation, times }) => {
        const THREE = await import('three');
        const { GLTFLoader } = await import('three/addons/loaders/GLTFLoader.js');
        const { samplePoses } = await import('/sample.mjs');
        return samplePoses(THREE, await new GLTFLoader().loadAsync(url), animation, times);
      }, { url, animation: job.animation, times: job.times });
      if (errors.length) throw new Error(`${job.file}: page errors: ${errors.join('; ')}`);
      console.log(JSON.stringify({ file: job.file, ...played }));
    }
  });
} catch (e) {
  console.error(e.message);
  process.exitCode = 1;
}
