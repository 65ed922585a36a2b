//! Value parsers for option values, shared by the subcommands: every message names the valid
//! range and what was given (clap adds the option's name). The options that take numbers accept
//! negative values as values (`--tol -1` is refused by the parser with its range, not taken for
//! an unknown flag).

use sinew::math::Real;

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
}
