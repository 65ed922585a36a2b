// The frame of the viewer's browser tests: the command line (URL SCREENSHOT.png), headless
// Chromium on a throw-away profile, console errors collected, the page opened and its model
// awaited; then the test's own checks; then the console checked, the browser closed and the
// profile removed. A failed check (`fail`) ends the run with its message and exit status 1.
// The launcher alone (`withChromium`) also serves the glTF checks of crates/sinew-cli/tests.
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

/** Throws the message of a failed check. */
export function fail(msg) {
  throw new Error(msg);
}

/** Chromium's flags of every run; `webgl` adds software WebGL (SwiftShader) for a page that draws. */
function chromiumArgs(webgl) {
  return [
    '--headless', '--no-sandbox', '--disable-gpu',
    ...(webgl ? ['--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'] : []),
    '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run',
    '--disable-quic',
  ];
}

/**
 * Runs `body(page, consoleErrors)` in headless Chromium (`CHROMIUM`, else /usr/bin/chromium) on a
 * throw-away profile (a folder named `profile` plus a suffix in the temporary folder), its page's
 * console errors and uncaught errors collected into `consoleErrors`; the browser is closed and the
 * profile removed however `body` ends. Returns what `body` returns, throws what it throws.
 */
export async function withChromium({ viewport, webgl = true, profile: prefix = 'sinew-view-chromium-' }, body) {
  const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';
  const profile = mkdtempSync(join(tmpdir(), prefix));
  const consoleErrors = [];
  let browser;
  try {
    browser = await chromium.launchPersistentContext(profile, {
      executablePath,
      headless: true,
      ...(viewport ? { viewport } : {}),
      args: chromiumArgs(webgl),
    });
    const page = browser.pages()[0] ?? (await browser.newPage());
    page.on('console', (m) => {
      if (m.type() === 'error') consoleErrors.push(m.text());
    });
    page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
    return await body(page, consoleErrors);
  } finally {
    if (browser) await browser.close().catch(() => {});
    rmSync(profile, { recursive: true, force: true });
  }
}

/**
 * Runs `check(page, shot)` on the page at the URL given on the command line, once the page has
 * loaded its model (`what` names it in the failure message). `check` returns the line printed on
 * success.
 */
export async function runPageTest({ script, viewport, what }, check) {
  const [url, shot] = process.argv.slice(2);
  if (!url || !shot) {
    console.error(`usage: node test/${script} URL SCREENSHOT.png`);
    process.exit(2);
  }
  try {
    await withChromium({ viewport }, async (page, consoleErrors) => {
      await page.goto(url);
      await page.waitForFunction(() => window.__sinew && window.__sinew.state.ready, null, { timeout: 30000 })
        .catch(() => fail(`the page did not load the ${what}`));
      const done = await check(page, shot);
      if (consoleErrors.length) fail(`console errors: ${consoleErrors.join('; ')}`);
      console.log(done);
    });
  } catch (e) {
    console.error(e.message);
    process.exitCode = 1;
  }
}
