// Validates glTF/GLB files with the Khronos glTF validator; prints one JSON line per file:
// {"file", "errors", "warnings", "messages": [first error and warning codes]}.
import { validateBytes } from 'gltf-validator';
import { readFile } from 'node:fs/promises';
import path from 'node:path';

for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const folder = path.dirname(file);
  const report = await validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) =>
      readFile(path.join(folder, decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  const issues = report.issues;
  const messages = issues.messages
    .filter((m) => m.severity <= 1)
    .slice(0, 20)
    .map((m) => `${m.severity === 0 ? 'error' : 'warning'} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  console.log(JSON.stringify({ file, errors: issues.numErrors, warnings: issues.numWarnings, messages }));
}
