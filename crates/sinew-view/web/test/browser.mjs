// End-to-end test of the viewer's page in headless Chromium.
//
// Usage: node test/browser.mjs URL SCREENSHOT.png
//
// Opens the page served by `sinew view humanoid`, clicks a joint, adds a target on it, drags
// the target's gizmo with synthetic mouse events, checks that the server's solve moved the
// effector onto the target, switches the method and checks that it still converges, checks
// that the page logged no console errors, checks that it sends heartbeats, and saves a
// screenshot. Exits non-zero on failure.
import { fail, runPageTest } from './page.mjs';

function dist(a, b) {
  return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

async function waitSettled(page, what) {
  await page.waitForFunction(() => window.__sinew && window.__sinew.settled(), null, { timeout: 15000 })
    .catch(() => fail(`no solve reply after ${what}`));
  return page.evaluate(() => window.__sinew.state.last);
}

async function drag(page, from, dx, dy, steps) {
  await page.mouse.move(from.x, from.y);
  await page.mouse.move(from.x + 1, from.y + 1);
  await page.mouse.down();
  for (let i = 1; i <= steps; i++) {
    await page.mouse.move(from.x + (dx * i) / steps, from.y + (dy * i) / steps);
    await page.waitForTimeout(16);
  }
  await page.mouse.up();
}

await runPageTest({ script: 'browser.mjs', viewport: { width: 1360, height: 900 }, what: 'model' }, async (page, shot) => {
  // Click the left wrist to select it, then add a target on it with the button.
  const joint = 'lWrist';
  const p = await page.evaluate((n) => window.__sinew.screenOf(n), joint);
  if (!p) fail(`no joint ${joint} on the page`);
  await page.mouse.click(p.x, p.y);
  const picked = await page.$eval('#target-frame', (s) => s.value);
  if (picked !== joint) fail(`clicking the joint selected '${picked}', not '${joint}'`);
  await page.click('#add-target');
  let last = await waitSettled(page, 'adding a target');
  if (last.status !== 'converged') fail(`a target on the effector itself did not converge: ${last.status}`);
  const start = await page.evaluate(() => window.__sinew.targetPosition(0));

  // Drag the gizmo's centre handle (it moves in the view plane).
  const before = last.stats.solves;
  const t = await page.evaluate(() => window.__sinew.targetScreen(0));
  const steps = 25;
  await drag(page, t, 70, -50, steps);
  last = await waitSettled(page, 'the drag');
  // The limb follows the mouse: about one solve per mouse move, not one at the end.
  const during = last.stats.solves - before;
  if (during < steps / 2) fail(`only ${during} solves during a drag of ${steps} mouse moves`);
  const target = await page.evaluate(() => window.__sinew.targetPosition(0));
  const moved = dist(start, target);
  if (moved < 0.05) fail(`the drag moved the target by only ${moved.toFixed(4)} (start ${start}, now ${target})`);
  const tol = await page.evaluate(() => window.__sinew.state.model.options.tolerance);
  const reached = last.targets[0];
  const off = dist(reached.position, target);
  if (last.status !== 'converged' || off > 2 * tol) {
    fail(`after the drag: status ${last.status}, effector ${reached.position} is ${off} from the target ${target}`);
  }
  const solves = last.stats.solves;
  const fps = await page.evaluate(() => window.__sinew.state.fps);
  console.log(`drag: target moved ${moved.toFixed(3)}, ${during} solves during ${steps} mouse moves, ${last.method} ${last.status}, error ${last.position_error.toExponential(2)}, ${solves} solves for ${last.stats.messages} messages, page at ${fps.toFixed(0)} frames/s`);

  // Switch the method: the reply says the new method and still converges.
  await page.selectOption('#method', 'lm');
  last = await waitSettled(page, 'switching the method');
  if (last.method !== 'lm') fail(`the reply's method is ${last.method}, not lm`);
  if (last.status !== 'converged') fail(`lm: ${last.status}`);
  // Drag once more with the new method.
  const t2 = await page.evaluate(() => window.__sinew.targetScreen(0));
  await drag(page, t2, -40, 30, 15);
  last = await waitSettled(page, 'the second drag');
  const target2 = await page.evaluate(() => window.__sinew.targetPosition(0));
  const off2 = dist(last.targets[0].position, target2);
  if (last.method !== 'lm' || last.status !== 'converged' || off2 > 2 * tol) {
    fail(`after the second drag: ${last.method} ${last.status}, effector ${off2} from the target`);
  }
  console.log(`lm: ${last.status} in ${last.iterations} iterations, error ${last.position_error.toExponential(2)}`);

  // The plot has the replayed trace of the last solve.
  await page.waitForFunction(() => window.__sinew.state.last.trace.length > 1, null, { timeout: 5000 })
    .catch(() => {});
  await page.evaluate(() => document.querySelector('#show-limits').click());
  await page.waitForTimeout(300);
  await page.screenshot({ path: shot });

  // Held at the shoulder, a target far beyond the arm is out of reach, and drawn red.
  await page.selectOption('#base', 'lShoulder');
  last = await waitSettled(page, 'choosing the shoulder as the base');
  if (last.base !== 'lShoulder') fail(`the reply's base is ${last.base}`);
  const t3 = await page.evaluate(() => window.__sinew.targetScreen(0));
  await drag(page, t3, -Math.min(600, t3.x - 20), 80, 20);
  last = await waitSettled(page, 'dragging out of reach');
  if (last.status !== 'unreachable' || !last.targets[0].unreachable) fail(`a far target: ${last.status}`);
  const colour = await page.evaluate(() => window.__sinew.targetColor(0));
  if (colour !== 0xff4a3d) fail(`an unreachable target is drawn in #${colour.toString(16)}, not red`);
  console.log(`out of reach: ${last.status}, ${last.position_error.toFixed(3)} short, drawn red`);

  // The page keeps its connection open with heartbeats (one every 10 s, ticked by a worker).
  await page.waitForFunction(() => window.__sinew.state.heartbeats > 0, null, { timeout: 25000 })
    .catch(() => fail('the page sent no heartbeat in 25 s'));
  const from = await page.evaluate(() => window.__sinew.state.heartbeatFrom);
  if (from !== 'worker') fail(`the heartbeat is ticked by a ${from}, not a worker`);
  const connection = await page.$eval('#connection', (e) => e.textContent);
  if (connection !== 'connected') fail(`after a heartbeat the page says '${connection}'`);
  console.log(`heartbeat: sent from a ${from}, still ${connection}`);

  const serverErrors = await page.evaluate(() => window.__sinew.state.errors);
  if (serverErrors.length) fail(`the server refused requests: ${JSON.stringify(serverErrors)}`);
  console.log(`screenshot: ${shot}`);
  return 'browser test passed';
});
