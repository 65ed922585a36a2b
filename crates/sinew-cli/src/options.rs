//! Value parsers for option values, shared by the subcommands: every message names the valid
//! range and what was given (clap adds the option's name). The options that take numbers accept
//! negative values as values (`--tol -1` is refused by the parser with its range, not taken for
//! an unknown flag).

use sinew::math::{Real, Vec3};
use sinew::motion::edit::{FrameSet, PinSpec, PinTarget};

/// A finite number, or a message naming what was expected.
fn number(s: &str) -> Result<Real, String> {
    let t = s.trim();
    match t.parse::<Real>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("'{t}' is not a finite number")),
        Err(_) => Err(format!("'{t}' is not a number")),
    }
}

/// A number `> 0` and `<= max`, in `unit` (for the message).
pub fn positive_at_most(s: &str, max: Real, unit: &str) -> Result<Real, String> {
    let v = number(s).map_err(|m| format!("{m}: expected a number > 0 and <= {max:e} {unit}"))?;
    if v > 0.0 && v <= max {
        Ok(v)
    } else {
        Err(format!(
            "must be > 0 and <= {max:e} {unit} (got {})",
            s.trim()
        ))
    }
}

/// A number `>= 0` and `<= max`, in `unit`.
pub fn non_negative_at_most(s: &str, max: Real, unit: &str) -> Result<Real, String> {
    let v = number(s).map_err(|m| format!("{m}: expected a number >= 0 and <= {max:e} {unit}"))?;
    if (0.0..=max).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "must be >= 0 and <= {max:e} {unit} (got {})",
            s.trim()
        ))
    }
}

/// A number with `|x| <= max`, in `unit`.
pub fn bounded(s: &str, max: Real, unit: &str) -> Result<Real, String> {
    let v = number(s)
        .map_err(|m| format!("{m}: expected a number from {:e} to {max:e} {unit}", -max))?;
    if v.abs() <= max {
        Ok(v)
    } else {
        Err(format!(
            "must be from {:e} to {max:e} {unit} (got {})",
            -max,
            s.trim()
        ))
    }
}

/// A whole number from `min` to `max`; `1e6`-style input is accepted when it is a whole number.
pub fn whole(s: &str, min: u64, max: u64) -> Result<u64, String> {
    let t = s.trim();
    let range = || format!("expected a whole number from {min} to {max} (got {t})");
    let v = match t.parse::<u64>() {
        Ok(v) => v,
        Err(_) => match t.parse::<Real>() {
            Ok(x) if x.is_finite() && x.fract() == 0.0 && x >= 0.0 && x <= max as Real => x as u64,
            _ => return Err(range()),
        },
    };
    if (min..=max).contains(&v) {
        Ok(v)
    } else {
        Err(range())
    }
}

/// The number of megabytes of `--max-file-size` as bytes: a number > 0, at most 1e6 MB (1 TB).
pub fn megabytes(s: &str) -> Result<u64, String> {
    let mb = positive_at_most(s, 1e6, "MB")?;
    Ok((mb * 1e6).round().max(1.0) as u64)
}

/// Largest magnitude of a number in a vector argument: far beyond any model, and small enough
/// that squared distances stay finite.
pub const MAX_COORDINATE: Real = 1e9;

/// Splits `JOINT=a,b,c` and reads exactly `N` finite numbers.
pub fn named<const N: usize>(s: &str, what: &str) -> Result<(String, [Real; N]), String> {
    let Some((name, values)) = s.rsplit_once('=') else {
        return Err(format!(
            "expected JOINT={what} (a joint or frame name, '=', then {N} numbers separated by commas)"
        ));
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("expected JOINT={what}: the joint name is empty"));
    }
    let parts: Vec<&str> = values.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!(
            "expected {N} numbers {what} after '=', got {}",
            parts.len()
        ));
    }
    let mut out = [0.0; N];
    for (i, (slot, p)) in out.iter_mut().zip(&parts).enumerate() {
        let v: Real = p
            .parse()
            .map_err(|_| format!("number {} of {what} is '{p}', which is not a number", i + 1))?;
        if !v.is_finite() {
            return Err(format!(
                "number {} of {what} is '{p}': NaN and infinity are not allowed",
                i + 1
            ));
        }
        if v.abs() > MAX_COORDINATE {
            return Err(format!(
                "number {} of {what} is '{p}': larger than {MAX_COORDINATE:e} in magnitude",
                i + 1
            ));
        }
        *slot = v;
    }
    Ok((name.to_string(), out))
}

/// Exactly `n` comma-separated finite numbers, each at most [`MAX_COORDINATE`] in magnitude.
pub fn numbers(text: &str, n: usize) -> Result<Vec<Real>, String> {
    let v: Vec<&str> = text.split(',').map(str::trim).collect();
    if v.len() != n {
        return Err(format!(
            "expected {n} comma-separated numbers, got {}",
            v.len()
        ));
    }
    v.iter()
        .map(|s| {
            s.parse::<Real>()
                .ok()
                .filter(|x| x.is_finite() && x.abs() <= MAX_COORDINATE)
                .ok_or_else(|| {
                    format!("'{s}' is not a finite number of magnitude <= {MAX_COORDINATE:e}")
                })
        })
        .collect()
}

/// A frame set `10-50` or `10,12,20-30` (0-based, ranges inclusive).
pub fn frames(text: &str) -> Result<FrameSet, String> {
    let bad = |m: String| format!("frames '{text}': {m}");
    let mut ranges = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        if part.is_empty() {
            return Err(bad("empty item".into()));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| bad(format!("'{s}' is not a frame number (0, 1, 2, ...)")))
        };
        ranges.push(match part.split_once('-') {
            Some((a, b)) => num(a)?..=num(b)?,
            None => {
                let a = num(part)?;
                a..=a
            }
        });
    }
    FrameSet::new(ranges).map_err(|e| bad(e.to_string()))
}

/// A pin `JOINT=x,y,z[@FRAMES]` (`relative`: `JOINT=dx,dz,height[@FRAMES]`, the GAMES-105 lab
/// target in the hips' heading frame).
pub fn pin(text: &str, relative: bool) -> Result<PinSpec, String> {
    let what = if relative {
        "--pin-relative JOINT=dx,dz,height[@FRAMES]"
    } else {
        "--pin JOINT=x,y,z[@FRAMES]"
    };
    let bad = |m: String| format!("{what}: '{text}': {m}");
    let (joint, rest) = text
        .split_once('=')
        .ok_or_else(|| bad("missing '='".into()))?;
    let joint = joint.trim();
    if joint.is_empty() {
        return Err(bad("missing joint name".into()));
    }
    let (nums, frame_set) = match rest.split_once('@') {
        Some((n, f)) => (n, Some(frames(f).map_err(bad)?)),
        None => (rest, None),
    };
    let v = numbers(nums, 3).map_err(bad)?;
    let target = if relative {
        PinTarget::Relative {
            dx: v[0],
            dz: v[1],
            height: v[2],
        }
    } else {
        PinTarget::World(Vec3::new(v[0], v[1], v[2]))
    };
    Ok(PinSpec {
        joint: joint.to_string(),
        target,
        frames: frame_set,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_numbers_take_scientific_notation_and_name_the_range() {
        assert_eq!(whole("1e6", 1, 10_000_000), Ok(1_000_000));
        assert_eq!(whole("25", 1, 100), Ok(25));
        let e = whole("1.5", 1, 100).unwrap_err();
        assert!(e.contains("from 1 to 100") && e.contains("1.5"), "{e}");
        assert!(whole("-5", 1, 100).unwrap_err().contains("-5"));
        assert!(whole("0", 1, 100).is_err());
        assert!(whole("1e30", 1, 100).is_err());
    }

    #[test]
    fn positive_numbers_refuse_zero_negative_and_nan() {
        assert_eq!(positive_at_most("1e-4", 1.0, "m"), Ok(1e-4));
        for bad in ["0", "-1", "nan", "inf", "2", "x"] {
            let e = positive_at_most(bad, 1.0, "m").unwrap_err();
            assert!(e.contains("> 0"), "{bad}: {e}");
        }
        assert_eq!(megabytes("0.5"), Ok(500_000));
    }

    #[test]
    fn pins_and_frame_sets_parse_and_name_what_is_wrong() {
        let p = pin("lWrist=1,2,3@4-6,9", false).unwrap();
        assert_eq!(p.joint, "lWrist");
        assert_eq!(p.target, PinTarget::World(Vec3::new(1.0, 2.0, 3.0)));
        let f = p.frames.unwrap();
        assert_eq!(f.ranges(), &[4..=6, 9..=9]);
        assert!(f.contains(5) && f.contains(9) && !f.contains(7) && !f.contains(3));
        let r = pin("lWrist=0.25,0.35,1.0", true).unwrap();
        assert_eq!(
            r.target,
            PinTarget::Relative {
                dx: 0.25,
                dz: 0.35,
                height: 1.0
            }
        );
        assert!(r.frames.is_none());
        for (text, needle) in [
            ("lWrist", "missing '='"),
            ("lWrist=1,2", "expected 3"),
            ("lWrist=1,2,x", "not a finite number"),
            ("lWrist=1,2,nan", "not a finite number"),
            ("lWrist=1,2,1e300", "not a finite number"),
            ("=1,2,3", "missing joint"),
            ("lWrist=1,2,3@5-2", "backwards"),
            ("lWrist=1,2,3@a-b", "not a frame number"),
            ("lWrist=1,2,3@", "empty item"),
        ] {
            let e = pin(text, false).unwrap_err();
            assert!(e.contains(needle), "{text}: {e}");
        }
        assert_eq!(numbers("0, 1 ,0,-2", 4), Ok(vec![0.0, 1.0, 0.0, -2.0]));
        assert!(numbers("0,1,0", 4).unwrap_err().contains("expected 4"));
    }
}
