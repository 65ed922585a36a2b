// Draws a skeleton from the server's description and poses: joints as spheres, bones as
// cylinders, frames as axes, joint limits as hinge arcs and swing cones.
import * as THREE from 'three';

const UP = new THREE.Vector3(0, 1, 0);

// A vector perpendicular to the unit `axis`, not normalised: x × axis, or y × axis when the
// axis is near x.
function perpendicular(axis) {
  const u = new THREE.Vector3(1, 0, 0).cross(axis);
  return u.length() > 1e-3 ? u : new THREE.Vector3(0, 1, 0).cross(axis);
}

// A triangle fan: `pts` holds the apex, then the n + 1 points of the rim (x, y, z each).
function fanMesh(pts, n, material) {
  const idx = [];
  for (let k = 1; k <= n; k++) idx.push(0, k, k + 1);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
  g.setIndex(idx);
  return new THREE.Mesh(g, material);
}

function poseOf(a) {
  return {
    p: new THREE.Vector3(a[0], a[1], a[2]),
    q: new THREE.Quaternion(a[3], a[4], a[5], a[6]),
  };
}

export class SkeletonView {
  // skeleton: {name, joints: [{name, parent, kind, axis, limit}], frames: [{name, joint}]}
  // size: the model's size [model units], for the radii.
  // options.worldFrameBones: also join frames fixed in the world to the root joints (a URDF
  // robot's root link carries its first joints).
  constructor(skeleton, size, colors, options = {}) {
    this.skeleton = skeleton;
    this.size = size;
    this.group = new THREE.Group();
    this.group.name = `skeleton:${skeleton.name}`;
    const r = Math.max(size * 0.012, 1e-4);
    this.radius = r;
    this.jointMat = new THREE.MeshStandardMaterial({ color: colors.joint, roughness: 0.5 });
    this.siteMat = new THREE.MeshStandardMaterial({ color: colors.site, roughness: 0.5 });
    this.boneMat = new THREE.MeshStandardMaterial({ color: colors.bone, roughness: 0.7 });
    this.contactMat = new THREE.MeshStandardMaterial({ color: 0xff9e3d, emissive: 0x552200 });
    this.pickMat = new THREE.MeshStandardMaterial({ color: 0x7fb2ff, emissive: 0x223355 });
    this.baseMat = new THREE.MeshStandardMaterial({ color: 0x7ddc8a, emissive: 0x113311 });
    const sphere = new THREE.SphereGeometry(r, 16, 12);
    const small = new THREE.SphereGeometry(r * 0.7, 12, 8);
    const cyl = new THREE.CylinderGeometry(r * 0.45, r * 0.45, 1, 8, 1);
    cyl.translate(0, 0.5, 0);
    this.joints = skeleton.joints.map((j) => {
      const m = new THREE.Mesh(sphere, this.jointMat);
      m.userData.frame = j.name;
      this.group.add(m);
      return m;
    });
    this.sites = skeleton.frames.map((f) => {
      const m = new THREE.Mesh(small, this.siteMat);
      m.userData.frame = f.name;
      this.group.add(m);
      return m;
    });
    // Bones: joint -> parent joint, frame -> its joint.
    this.bones = [];
    skeleton.joints.forEach((j, i) => {
      if (j.parent !== null && j.parent !== undefined) this.bones.push({ from: ['j', j.parent], to: ['j', i] });
    });
    skeleton.frames.forEach((f, i) => {
      if (f.joint !== null && f.joint !== undefined) this.bones.push({ from: ['j', f.joint], to: ['f', i] });
      else if (options.worldFrameBones) {
        skeleton.joints.forEach((j, k) => {
          if (j.parent === null || j.parent === undefined) this.bones.push({ from: ['f', i], to: ['j', k] });
        });
      }
    });
    for (const b of this.bones) {
      b.mesh = new THREE.Mesh(cyl, this.boneMat);
      this.group.add(b.mesh);
    }
    // Frames: axes on every joint and frame.
    this.axes = new THREE.Group();
    this.axes.visible = false;
    const axisLen = size * 0.05;
    this.jointAxes = skeleton.joints.map(() => this.axes.add(new THREE.AxesHelper(axisLen)).children.at(-1));
    this.siteAxes = skeleton.frames.map(() => this.axes.add(new THREE.AxesHelper(axisLen * 0.7)).children.at(-1));
    this.group.add(this.axes);
    // Limits.
    this.limits = new THREE.Group();
    this.limits.visible = false;
    this.group.add(this.limits);
    this.limitViews = [];
    this.pose = null;
    this.highlighted = new Map();
  }

  pickables() {
    return [...this.joints, ...this.sites];
  }

  world(kind, i) {
    return kind === 'j' ? this.jointPoses[i] : this.sitePoses[i];
  }

  // Frame pose by name, in model coordinates: {p, q}, or null.
  framePose(name) {
    if (!this.pose) return null;
    const j = this.skeleton.joints.findIndex((x) => x.name === name);
    if (j >= 0) return this.jointPoses[j];
    const f = this.skeleton.frames.findIndex((x) => x.name === name);
    if (f >= 0) return this.sitePoses[f];
    return null;
  }

  frameMesh(name) {
    return this.pickables().find((m) => m.userData.frame === name) ?? null;
  }

  update(pose) {
    this.pose = pose;
    this.jointPoses = pose.joints.map(poseOf);
    this.sitePoses = pose.frames.map(poseOf);
    this.jointPoses.forEach((x, i) => {
      this.joints[i].position.copy(x.p);
      this.jointAxes[i].position.copy(x.p);
      this.jointAxes[i].quaternion.copy(x.q);
    });
    this.sitePoses.forEach((x, i) => {
      this.sites[i].position.copy(x.p);
      this.siteAxes[i].position.copy(x.p);
      this.siteAxes[i].quaternion.copy(x.q);
    });
    const d = new THREE.Vector3();
    for (const b of this.bones) {
      const a = this.world(...b.from).p;
      const c = this.world(...b.to).p;
      d.subVectors(c, a);
      const len = d.length();
      if (len < 1e-9) {
        b.mesh.visible = false;
        continue;
      }
      b.mesh.visible = true;
      b.mesh.position.copy(a);
      b.mesh.quaternion.setFromUnitVectors(UP, d.divideScalar(len));
      b.mesh.scale.set(1, len, 1);
    }
    if (this.limits.visible) this.updateLimits();
  }

  setFramesVisible(v) {
    this.axes.visible = v;
  }

  setLimitsVisible(v) {
    this.limits.visible = v;
    if (v && this.limitViews.length === 0) this.buildLimits();
    if (v && this.pose) this.updateLimits();
  }

  // Child offset of joint i in its own frame (the bone direction at zero motion): toward its
  // first child joint, else its first frame, skipping those at the joint itself (an MJCF body's
  // frame sits at its joint).
  childOffset(i) {
    const joint = this.jointPoses[i];
    const inv = joint.q.clone().invert();
    const candidates = [];
    this.skeleton.joints.forEach((j, k) => { if (j.parent === i) candidates.push(this.jointPoses[k].p); });
    this.skeleton.frames.forEach((x, k) => { if (x.joint === i) candidates.push(this.sitePoses[k].p); });
    const p = candidates.find((c) => c.distanceTo(joint.p) > 1e-9) ?? candidates[0];
    if (!p) return null;
    return p.clone().sub(joint.p).applyQuaternion(inv);
  }

  buildLimits() {
    if (!this.pose) return;
    const fan = new THREE.MeshBasicMaterial({ color: 0x3d9bff, transparent: true, opacity: 0.28, side: THREE.DoubleSide, depthWrite: false });
    const cone = new THREE.MeshBasicMaterial({ color: 0xffb347, transparent: true, opacity: 0.22, side: THREE.DoubleSide, depthWrite: false });
    const line = new THREE.LineBasicMaterial({ color: 0xffffff });
    this.skeleton.joints.forEach((j, i) => {
      if (!j.limit) return;
      const off = this.childOffset(i);
      const len = off ? off.length() : 0;
      const r = Math.max(len * 0.5, this.size * 0.04);
      const holder = new THREE.Group();
      let needle = null;
      if (j.limit.kind === 'range' && j.kind === 'revolute' && j.axis) {
        const axis = new THREE.Vector3(...j.axis).normalize();
        let u = off ? off.clone().sub(axis.clone().multiplyScalar(off.dot(axis))) : new THREE.Vector3();
        if (u.length() < 1e-9) u = perpendicular(axis);
        u.normalize();
        const lo = Math.max(j.limit.lower, -Math.PI * 4), hi = Math.min(j.limit.upper, Math.PI * 4);
        const n = 48;
        const pts = [0, 0, 0];
        for (let k = 0; k <= n; k++) {
          const t = lo + ((hi - lo) * k) / n;
          const v = u.clone().applyAxisAngle(axis, t).multiplyScalar(r);
          pts.push(v.x, v.y, v.z);
        }
        holder.add(fanMesh(pts, n, fan));
        const ng = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), u.clone().multiplyScalar(r * 1.15)]);
        needle = new THREE.Line(ng, line);
        needle.userData = { axis, q: j.q_index };
        holder.add(needle);
      } else if (j.limit.kind === 'range' && j.kind === 'prismatic' && j.axis) {
        const axis = new THREE.Vector3(...j.axis).normalize();
        const g = new THREE.BufferGeometry().setFromPoints([axis.clone().multiplyScalar(j.limit.lower), axis.clone().multiplyScalar(j.limit.upper)]);
        holder.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0x3d9bff })));
      } else if (j.limit.kind === 'swing_twist') {
        const swing = Math.min(Math.max(j.limit.swing, 0.01), Math.PI * 0.5);
        const h = r * Math.cos(swing), rad = r * Math.sin(swing);
        const g = new THREE.ConeGeometry(rad, h, 32, 1, true);
        // Apex at the joint, opening along +y, then turned onto the twist axis.
        g.rotateX(Math.PI);
        g.translate(0, h / 2, 0);
        const m = new THREE.Mesh(g, cone);
        m.quaternion.setFromUnitVectors(UP, new THREE.Vector3(...j.limit.axis).normalize());
        holder.add(m);
      } else if (j.limit.kind === 'rotation_angle') {
        // Any rotation by at most max keeps the bone within max of its rest direction: a cone
        // about the bone, apex at the joint, half-angle max (opening backward past 90°).
        const a = Math.min(Math.max(j.limit.max, 0.01), Math.PI);
        const axis = off && len > 1e-9 ? off.clone().normalize() : UP.clone();
        const u = perpendicular(axis).normalize();
        const w = axis.clone().cross(u);
        const n = 32;
        const pts = [0, 0, 0];
        for (let k = 0; k <= n; k++) {
          const phi = (2 * Math.PI * k) / n;
          const v = axis.clone().multiplyScalar(Math.cos(a))
            .add(u.clone().multiplyScalar(Math.sin(a) * Math.cos(phi)))
            .add(w.clone().multiplyScalar(Math.sin(a) * Math.sin(phi)))
            .multiplyScalar(r);
          pts.push(v.x, v.y, v.z);
        }
        holder.add(fanMesh(pts, n, cone));
      } else return;
      this.limits.add(holder);
      this.limitViews.push({ i, kind: j.limit.kind, holder, needle });
    });
  }

  updateLimits() {
    for (const v of this.limitViews) {
      const pl = this.pose.placements[v.i];
      if (!pl) continue;
      v.holder.position.set(pl[0], pl[1], pl[2]);
      v.holder.quaternion.set(pl[3], pl[4], pl[5], pl[6]);
      if (v.needle) {
        const angle = this.pose.q[v.needle.userData.q];
        v.needle.quaternion.setFromAxisAngle(v.needle.userData.axis, angle);
      }
    }
  }

  // Marks frames: names -> material key ('contact', 'pick', 'base'); others back to normal.
  mark(names, kind) {
    for (const [mesh, k] of this.highlighted) {
      if (k === kind) {
        mesh.material = this.joints.includes(mesh) ? this.jointMat : this.siteMat;
        mesh.scale.setScalar(1);
        this.highlighted.delete(mesh);
      }
    }
    const mat = kind === 'contact' ? this.contactMat : kind === 'base' ? this.baseMat : this.pickMat;
    for (const n of names) {
      const m = this.frameMesh(n);
      if (!m) continue;
      m.material = mat;
      m.scale.setScalar(kind === 'contact' ? 1.8 : 1.4);
      this.highlighted.set(m, kind);
    }
  }
}
