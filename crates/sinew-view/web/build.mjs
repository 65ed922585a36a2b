// Bundles the viewer's page (src/main.js and its three.js imports) into one ES module.
// Usage: node build.mjs OUTFILE
import * as esbuild from 'esbuild';

const outfile = process.argv[2] ?? 'dist/app.js';
await esbuild.build({
  entryPoints: ['src/main.js'],
  bundle: true,
  format: 'esm',
  minify: true,
  target: 'es2020',
  legalComments: 'eof',
  logLevel: 'error',
  outfile,
});
