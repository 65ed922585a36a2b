// The error-against-iteration plot of the last solve, on a canvas, log scale.

function fmt(x) {
  if (x === 0) return '0';
  return x.toExponential(0);
}

export function drawPlot(canvas, trace, tolerance, note) {
  const ctx = canvas.getContext('2d');
  const w = canvas.width, h = canvas.height;
  ctx.clearRect(0, 0, w, h);
  ctx.font = '10px system-ui, sans-serif';
  ctx.fillStyle = '#8d96a6';
  if (!trace || trace.length < 2) {
    ctx.fillText(note || 'no iterations to plot', 8, h / 2);
    return;
  }
  const left = 38, right = 8, top = 8, bottom = 18;
  const floor = Math.max(tolerance * 0.01, 1e-12);
  const ys = trace.map((e) => Math.log10(Math.max(e, floor)));
  let lo = Math.min(...ys, Math.log10(Math.max(tolerance, floor)));
  let hi = Math.max(...ys);
  if (hi - lo < 1) { hi += 0.5; lo -= 0.5; }
  lo = Math.floor(lo); hi = Math.ceil(hi);
  const n = trace.length - 1;
  const X = (i) => left + ((w - left - right) * i) / n;
  const Y = (y) => top + ((h - top - bottom) * (hi - y)) / (hi - lo);
  // Axes and decades.
  ctx.strokeStyle = '#3a3f4a';
  ctx.lineWidth = 1;
  for (let d = lo; d <= hi; d++) {
    ctx.beginPath(); ctx.moveTo(left, Y(d)); ctx.lineTo(w - right, Y(d)); ctx.stroke();
    ctx.fillText(fmt(10 ** d), 2, Y(d) + 3);
  }
  ctx.fillText('0', left - 2, h - 4);
  ctx.fillText(`${n} iterations`, w - right - 60, h - 4);
  // Tolerance.
  ctx.strokeStyle = '#7ddc8a';
  ctx.setLineDash([4, 3]);
  ctx.beginPath(); ctx.moveTo(left, Y(Math.log10(Math.max(tolerance, floor)))); ctx.lineTo(w - right, Y(Math.log10(Math.max(tolerance, floor)))); ctx.stroke();
  ctx.setLineDash([]);
  // The error.
  ctx.strokeStyle = '#a9c3ff';
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  ys.forEach((y, i) => (i ? ctx.lineTo(X(i), Y(y)) : ctx.moveTo(X(i), Y(y))));
  ctx.stroke();
  ctx.fillStyle = '#a9c3ff';
  ys.forEach((y, i) => ctx.fillRect(X(i) - 1.5, Y(y) - 1.5, 3, 3));
}
