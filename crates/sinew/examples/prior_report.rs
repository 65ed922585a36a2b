//! The held-out evaluation of the pose priors on every skeleton of the data folder, as Markdown
//! tables: for each data set, priors fitted on its training clips (mirror-augmented, the default
//! fitting options) and evaluated on its test clips, never on frames seen in fitting, with 5
//! effectors (head, hands, feet), 3 (head and hands, root position given) and 2 (hands), plus 5
//! at the limb tips (end sites) for comparison.
//!
//! - GAMES-105: trained on idle, run and walk-and-turn; tested on walk60. Then each other
//!   GAMES-105 clip held out in turn (trained on the other three; 5 effectors only).
//! - CMU 131: trained on 131_01, tested on 131_03.
//! - CMU 01_03 (climb) and the DAZ conversion 02_02 (one clip each, when present): trained on the
//!   first two thirds, tested on the last third.
//!
//! ```text
//! cargo run --release -p sinew --example prior_report -- ../shared/data/bvh
//! ```
//!
//! The folder defaults to `data/bvh`.

use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::math::Real;
use sinew::prior::eval::{
    EffectorSet, Effectors, EvalOptions, Method, TestClip, evaluate, preset_effectors,
    tip_effectors,
};
use sinew::prior::{FitOptions, PosePrior, TrainingClip};
use std::path::Path;

struct Set<'a> {
    name: String,
    train: Vec<TrainingClip<'a>>,
    test: TestClip<'a>,
    stride: usize,
    /// All effector sets, or only the two sets of five.
    all_sets: bool,
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "data/bvh".to_string());
    let load = |n: &str| -> Option<Bvh> {
        let p = Path::new(&dir).join(n);
        p.exists()
            .then(|| load_bvh(&p, &BvhOptions::default()).expect("a readable clip"))
    };
    let games: Vec<Option<Bvh>> = [
        "games105_idle.bvh",
        "games105_run_forward.bvh",
        "games105_walk_and_turn_right.bvh",
        "games105_walk60.bvh",
    ]
    .iter()
    .map(|n| load(n))
    .collect();
    let c131 = (load("cmu_131_01.bvh"), load("cmu_131_03.bvh"));
    let climb = load("cmu_01_03_climb.bvh");
    let daz = load("cmu_daz_02_02.bvh");
    let mut sets = Vec::new();
    if games.iter().all(|g| g.is_some()) {
        let g: Vec<&Bvh> = games.iter().flatten().collect();
        let names = ["idle", "run_forward", "walk_and_turn_right", "walk60"];
        for t in [3, 0, 1, 2] {
            sets.push(Set {
                name: format!("GAMES-105 (test: {})", names[t]),
                train: (0..4)
                    .filter(|&i| i != t)
                    .map(|i| TrainingClip::new(names[i], &g[i].model, &g[i].clip.frames))
                    .collect(),
                test: TestClip {
                    name: names[t],
                    model: &g[t].model,
                    frames: &g[t].clip.frames,
                },
                stride: 3,
                all_sets: t == 3,
            });
        }
    }
    if let (Some(a), Some(b)) = (&c131.0, &c131.1) {
        sets.push(Set {
            name: "CMU 131 (test: 131_03)".into(),
            train: vec![TrainingClip::new("131_01", &a.model, &a.clip.frames)],
            test: TestClip {
                name: "131_03",
                model: &b.model,
                frames: &b.clip.frames,
            },
            stride: 5,
            all_sets: true,
        });
    }
    for (name, clip, stride) in [
        ("CMU 01_03 climb (test: last third)", &climb, 10),
        ("CMU DAZ 02_02 (test: last third)", &daz, 3),
    ] {
        if let Some(b) = clip {
            let split = 2 * b.clip.frames.len() / 3;
            sets.push(Set {
                name: name.into(),
                train: vec![TrainingClip::new(
                    "first two thirds",
                    &b.model,
                    &b.clip.frames[..split],
                )],
                test: TestClip {
                    name: "last third",
                    model: &b.model,
                    frames: &b.clip.frames[split..],
                },
                stride,
                all_sets: true,
            });
        }
    }
    for set in &sets {
        let priors: Vec<PosePrior> = [1, 4, 8, 16]
            .iter()
            .map(|&k| {
                let opts = FitOptions {
                    components: k,
                    mirror: true,
                    ..Default::default()
                };
                PosePrior::fit(&set.train, &opts, &mut |_, _| {})
                    .expect("a fit")
                    .0
            })
            .collect();
        let mut methods = vec![Method::DlsRest, Method::DlsNullspace];
        methods.extend(priors.iter().map(Method::Prior));
        let m = set.test.model;
        let effector_sets: Vec<(&str, Effectors)> = vec![
            (
                "5",
                preset_effectors(m, EffectorSet::Five).expect("effectors"),
            ),
            (
                "3 + root",
                preset_effectors(m, EffectorSet::Vr).expect("effectors"),
            ),
            (
                "2",
                preset_effectors(m, EffectorSet::Hands).expect("effectors"),
            ),
            (
                "5 at the tips",
                tip_effectors(m, EffectorSet::Five).expect("effectors"),
            ),
        ];
        for (label, eff) in effector_sets
            .into_iter()
            .filter(|(l, _)| set.all_sets || l.starts_with('5'))
        {
            let opts = EvalOptions {
                frame_stride: set.stride,
                ..Default::default()
            };
            let r = evaluate(&[set.test], &eff, &methods, &opts).expect("an evaluation");
            let dls = r.methods[0].mpjpe_cm;
            println!(
                "\n### {}: {} effectors ({}{}), {} test frames\n",
                set.name,
                label,
                eff.frames.join(", "),
                if eff.root_position { " + root" } else { "" },
                r.frames
            );
            println!(
                "| method | MPJPE cm | vs dls-rest | angle deg | effector mm | time us | converged |"
            );
            println!("|---|---|---|---|---|---|---|");
            for x in &r.methods {
                println!(
                    "| {} | {:.2} | {:.2}x | {:.2} | {:.2} | {:.0} | {:.0}% |",
                    x.name,
                    x.mpjpe_cm,
                    x.mpjpe_cm / dls.max(Real::MIN_POSITIVE),
                    x.angle_deg,
                    x.effector_mm,
                    x.time_us,
                    100.0 * x.converged
                );
            }
        }
    }
}
