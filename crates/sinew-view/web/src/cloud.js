// The workspace cloud: the server's sample of a chain's reachable workspace (one point per
// sampled configuration, in the model's world frame), coloured by dexterity.
import * as THREE from 'three';

// Viridis at eleven stops (matplotlib's values), from 0 (dark blue) to 1 (yellow).
const VIRIDIS = [
  [0.267, 0.005, 0.329], [0.283, 0.141, 0.458], [0.254, 0.265, 0.530], [0.207, 0.372, 0.553],
  [0.164, 0.471, 0.558], [0.128, 0.567, 0.551], [0.135, 0.659, 0.518], [0.267, 0.749, 0.441],
  [0.478, 0.821, 0.318], [0.741, 0.873, 0.150], [0.993, 0.906, 0.144],
];

export function viridis(t) {
  const x = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(x));
  const f = x - i;
  const a = VIRIDIS[i], b = VIRIDIS[i + 1];
  return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
}

// What the colour of point i says: manipulability over the largest, or closed-form solutions
// over eight.
function shade(cloud, mode, i) {
  if (mode === 'solutions' && cloud.solutions) return cloud.solutions[i] / 8;
  const top = cloud.manipulability_max > 0 ? cloud.manipulability_max : 1;
  return cloud.manipulability[i] / top;
}

// A THREE.Points of the cloud, point size from the model's size.
export function cloudPoints(cloud, size, mode) {
  const n = cloud.points.length;
  const pos = new Float32Array(3 * n);
  for (let i = 0; i < n; i++) {
    const p = cloud.points[i];
    pos[3 * i] = p[0];
    pos[3 * i + 1] = p[1];
    pos[3 * i + 2] = p[2];
  }
  const geom = new THREE.BufferGeometry();
  geom.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  geom.setAttribute('color', new THREE.BufferAttribute(new Float32Array(3 * n), 3));
  const mat = new THREE.PointsMaterial({ size: size * 0.008, vertexColors: true, sizeAttenuation: true });
  const points = new THREE.Points(geom, mat);
  points.name = 'workspace';
  recolour(points, cloud, mode);
  return points;
}

// Colours the points by `mode` ('manipulability' or 'solutions'). Viridis is given in sRGB;
// vertex colours are linear (three.js converts its output to sRGB).
export function recolour(points, cloud, mode) {
  const col = points.geometry.getAttribute('color');
  const c = new THREE.Color();
  for (let i = 0; i < cloud.points.length; i++) {
    const [r, g, b] = viridis(shade(cloud, mode, i));
    c.setRGB(r, g, b, THREE.SRGBColorSpace);
    col.setXYZ(i, c.r, c.g, c.b);
  }
  col.needsUpdate = true;
}

// The sRGB colour of point i, [r, g, b] in 0..1.
export function colourOf(points, i) {
  const col = points.geometry.getAttribute('color');
  const c = new THREE.Color().setRGB(col.getX(i), col.getY(i), col.getZ(i));
  const out = {};
  c.getRGB(out, THREE.SRGBColorSpace);
  return [out.r, out.g, out.b];
}

// The legend under the controls.
export function legend(cloud, mode) {
  const where = `${cloud.samples} samples of ${cloud.base} → ${cloud.tip} (seed ${cloud.seed}), reach ${cloud.reach.toFixed(3)}, volume ${cloud.volume.toPrecision(3)}`;
  if (mode === 'solutions' && cloud.solutions) {
    return `${where}; colour: closed-form solutions, 0 (dark blue) to 8 (yellow); ${cloud.method}`;
  }
  return `${where}; colour: manipulability, 0 (dark blue) to ${cloud.manipulability_max.toPrecision(3)} (yellow)`;
}
