// What play.mjs (in Node) and play_browser.mjs (in a page) both do with a loaded glTF: play
// animation `animation` with an AnimationMixer at each of `times` and read the world position
// of every named node. `THREE` is the three.js module of the caller (Node imports it by path,
// the page by its import map). Returns {duration, tracks, poses: [{name: [x, y, z]}]}.
export function samplePoses(THREE, gltf, animation, times) {
  const scene = gltf.scene;
  const clip = gltf.animations[animation];
  if (!clip) throw new Error(`no animation ${animation} (the file has ${gltf.animations.length})`);
  const mixer = new THREE.AnimationMixer(scene);
  const action = mixer.clipAction(clip);
  // Sample within the clip: at its end time hold the last key (a repeating action would wrap to
  // the first frame there).
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const poses = [];
  for (const t of times) {
    // A clamped action that reached its end is paused, and a paused action does not advance:
    // `mixer.setTime` alone would then pose every later time at 0. Each time starts afresh.
    action.reset();
    mixer.setTime(t);
    scene.updateMatrixWorld(true);
    const pose = {};
    scene.traverse((o) => {
      if (o.name && !o.isMesh) {
        const p = new THREE.Vector3().setFromMatrixPosition(o.matrixWorld);
        pose[o.userData.name ?? o.name] = [p.x, p.y, p.z];
      }
    });
    poses.push(pose);
  }
  return { duration: clip.duration, tracks: clip.tracks.length, poses };
}
