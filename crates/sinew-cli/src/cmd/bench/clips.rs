//! The clip-editing section: whole edits of a folder of clips on pools of 1 and 2 threads.

use super::*;

/// Where the clip-editing section takes its clips from, and the clips (read and with their
/// humanoid roles): the folder given, else `../shared/data/bvh` when it exists, else `data/bvh`,
/// else the built-in walk.
pub(super) fn edit_clips(dir: Option<&Path>) -> Result<(String, Vec<Clip>), CliError> {
    let dir = match dir {
        Some(d) if !d.is_dir() => {
            return Err(CliError::input(format!(
                "--clips: '{}' is not a folder",
                d.display()
            )));
        }
        Some(d) => Some(d.to_path_buf()),
        None => ["../shared/data/bvh", "data/bvh"]
            .iter()
            .map(PathBuf::from)
            .find(|p| p.is_dir()),
    };
    match dir {
        Some(d) => {
            let clips = edit::bvh_files(&d)?
                .iter()
                .map(|p| edit::load_clip(p, None))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((d.display().to_string(), clips))
        }
        None => {
            let doc = parse(HUMANOID).map_err(|e| CliError::other(e.message))?;
            let bvh = from_document(doc.clone(), "games105_walk60", &BvhOptions::default())
                .map_err(|e| CliError::other(e.to_string()))?;
            let map =
                HumanoidMap::detect(&bvh.model).map_err(|e| CliError::other(e.to_string()))?;
            let clip = Clip {
                path: PathBuf::from("games105_walk60.bvh"),
                bvh,
                doc,
                map,
                gltf: None,
            };
            Ok(("the built-in walk".into(), vec![clip]))
        }
    }
}

/// The clip-editing throughput: frames per second on a pool of 1 thread and of 2.
pub(super) struct EditBench {
    pub(super) source: String,
    pub(super) clips: usize,
    pub(super) frames: usize,
    /// Threads and wall time [s].
    pub(super) runs: Vec<(usize, f64)>,
}

impl EditBench {
    pub(super) fn fps(&self, k: usize) -> f64 {
        self.frames as f64 / self.runs[k].1.max(1e-12)
    }
    /// Frames per second on 2 threads over 1 thread.
    pub(super) fn ratio(&self) -> f64 {
        self.fps(1) / self.fps(0).max(1e-12)
    }
    pub(super) fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "command": "sinew edit --lock-feet", "source": self.source, "clips": self.clips,
            "frames": self.frames, "repeats": EDIT_REPEATS,
            "runs": self.runs.iter().enumerate().map(|(k, (t, secs))| serde_json::json!({
                "threads": t, "seconds": tidy(*secs, 6), "frames_per_s": tidy(self.fps(k), 1),
            })).collect::<Vec<_>>(),
            "ratio_2_over_1": tidy(self.ratio(), 3),
        })
    }
    pub(super) fn write(&self, out: &mut dyn Write, gap: bool) -> Result<(), CliError> {
        if gap {
            writeln!(out)?;
        }
        writeln!(
            out,
            "clip editing: sinew edit --lock-feet on {} clip{} from {} ({} frames; solving and BVH text in memory, clips read before the clock; median of {EDIT_REPEATS} runs)",
            self.clips,
            if self.clips == 1 { "" } else { "s" },
            self.source,
            self.frames
        )?;
        writeln!(
            out,
            "  {:>7} {:>10} {:>10}",
            "threads", "seconds", "frames/s"
        )?;
        for (k, (t, secs)) in self.runs.iter().enumerate() {
            writeln!(out, "  {t:>7} {secs:>10.3} {:>10.0}", self.fps(k))?;
        }
        writeln!(
            out,
            "  frames/s on 2 threads / 1 thread: {:.2}x (clips are edited in parallel, each on one thread)",
            self.ratio()
        )?;
        Ok(())
    }
}

/// Timed runs of the clip-editing section per pool size (after one untimed warm-up run); the
/// median is reported.
pub(super) const EDIT_REPEATS: usize = 3;

/// Runs of the clip-editing section over all clips: the warm-up and the timed ones.
pub(super) const EDIT_RUNS: usize = 1 + 2 * EDIT_REPEATS;

/// Runs the lock-feet edit of `sinew edit` on every clip, as `sinew edit` does on a folder (the
/// clips in parallel), on a pool of 1 thread and one of 2: each clip solved, put back into its
/// own channel layout and written as BVH text to memory. One untimed warm-up run on the 1-thread
/// pool, then the two pools take turns, [`EDIT_REPEATS`] timed runs each; the median time counts.
pub(super) fn run_edit_section(
    source: &str,
    clips: &[Clip],
    bar: &ProgressBar,
) -> Result<EditBench, CliError> {
    let spec = EditSpec {
        lock_feet: true,
        ..EditSpec::default()
    };
    let frames = clips.iter().map(|c| c.bvh.clip.len()).sum();
    let pools = [1, 2]
        .into_iter()
        .map(|threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map(|p| (threads, p))
                .map_err(|e| CliError::other(format!("cannot start {threads} threads: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let run = |pool: &rayon::ThreadPool| -> Result<f64, CliError> {
        let clock = Instant::now();
        let bytes: Vec<usize> = pool.install(|| {
            clips
                .par_iter()
                .map(|c| {
                    let (_, doc) = edit::edit_document(c, &spec, bar)?;
                    Ok(to_string(&doc)
                        .map_err(|e| CliError::other(format!("cannot write the edited clip: {e}")))?
                        .len())
                })
                .collect::<Result<Vec<_>, CliError>>()
        })?;
        let seconds = clock.elapsed().as_secs_f64();
        if bytes.contains(&0) {
            return Err(CliError::other("an edited clip wrote no BVH text"));
        }
        Ok(seconds)
    };
    bar.set_prefix("clip editing, warm-up");
    run(&pools[0].1)?;
    let mut times = vec![Vec::with_capacity(EDIT_REPEATS); pools.len()];
    for _ in 0..EDIT_REPEATS {
        for (k, (threads, pool)) in pools.iter().enumerate() {
            bar.set_prefix(format!("clip editing, {threads} thr"));
            times[k].push(run(pool)?);
        }
    }
    let runs = pools
        .iter()
        .zip(&mut times)
        .map(|((threads, _), t)| {
            t.sort_by(|a, b| a.total_cmp(b));
            (*threads, t[t.len() / 2])
        })
        .collect();
    Ok(EditBench {
        source: source.into(),
        clips: clips.len(),
        frames,
        runs,
    })
}
