// End-to-end test of a retarget view in headless Chromium.
//
// Usage: node test/retarget.mjs URL SCREENSHOT.png
//
// Opens the page served by `sinew view --retarget SOURCE.bvh --to TARGET`, checks that both
// clips are drawn with the mapping lines between them, plays the clip and checks that the frame
// advances with the lines kept, scrubs to a frame, checks that the page logged no console
// errors, and saves a screenshot. Exits non-zero on failure.
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const [url, shot] = process.argv.slice(2);
if (!url || !shot) {
  console.error('usage: node test/retarget.mjs URL SCREENSHOT.png');
  process.exit(2);
}
const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';
const profile = mkdtempSync(join(tmpdir(), 'sinew-view-chromium-'));
const consoleErrors = [];
let browser;

function fail(msg) {
  throw new Error(msg);
}

async function main() {
  browser = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    viewport: { width: 1360, height: 900 },
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--use-gl=angle', '--use-angle=swiftshader',
      '--enable-unsafe-swiftshader', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--disable-quic',
    ],
  });
  const page = browser.pages()[0] ?? (await browser.newPage());
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
  await page.goto(url);
  await page.waitForFunction(() => window.__sinew && window.__sinew.state.ready, null, { timeout: 30000 })
    .catch(() => fail('the page did not load the retarget'));
  const roles = await page.evaluate(() => window.__sinew.state.model.clips.map((c) => c.role));
  if (roles.join(',') !== 'retarget,source') fail(`clips ${roles}`);
  if ((await page.evaluate(() => window.__sinew.clipViews())) !== 2) fail('two clip views expected');
  await page.waitForFunction(() => window.__sinew.mappingLines() > 0, null, { timeout: 15000 })
    .catch(() => fail('no mapping lines were drawn'));
  const mapped = await page.evaluate(() => window.__sinew.state.model.clips[1].mapping.length);
  const lines = await page.evaluate(() => window.__sinew.mappingLines());
  if (lines !== mapped) fail(`${lines} lines drawn for ${mapped} mapped key bodies`);

  // Play: the frame advances and the lines follow.
  await page.click('#play');
  await page.waitForFunction(() => window.__sinew.state.clip.frame > 5, null, { timeout: 15000 })
    .catch(() => fail('playing did not advance the frame'));
  await page.click('#play');
  if ((await page.evaluate(() => window.__sinew.mappingLines())) !== mapped) fail('lines lost while playing');
  // Scrub to a frame.
  await page.evaluate(() => {
    const s = document.getElementById('scrub');
    s.value = '40';
    s.dispatchEvent(new Event('input'));
  });
  await page.waitForFunction(() => document.getElementById('clip-time').textContent.startsWith('frame 40 '), null, { timeout: 15000 })
    .catch(() => fail('scrubbing did not show frame 40'));
  await page.screenshot({ path: shot });
  if (consoleErrors.length) fail(`console errors: ${consoleErrors.join('; ')}`);
  console.log(`retarget view ok: ${mapped} key bodies mapped, played and scrubbed`);
}

main()
  .then(async () => {
    await browser.close();
    rmSync(profile, { recursive: true, force: true });
  })
  .catch(async (e) => {
    console.error(e.message);
    if (browser) await browser.close().catch(() => {});
    rmSync(profile, { recursive: true, force: true });
    process.exit(1);
  });
