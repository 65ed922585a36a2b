//! Small dense linear algebra on caller-owned buffers, so that solver steps allocate nothing:
//! Cholesky solves of symmetric positive definite systems and a one-sided Jacobi SVD.
//! Matrices are column-major slices (`a[r + c * rows]`), as in nalgebra.

use crate::math::Real;

/// Solves `A x = b` in place for a symmetric positive definite `n x n` matrix `a` (column-major,
/// overwritten by its Cholesky factor). Returns `false` (leaving `b` unspecified) when `A` is not
/// positive definite to working precision. Crate-internal: the solvers size `a` and `b`
/// themselves (at least `n * n` and `n`), so only the debug build checks them.
pub(crate) fn cholesky_solve(a: &mut [Real], n: usize, b: &mut [Real]) -> bool {
    debug_assert!(a.len() >= n * n && b.len() >= n);
    // Left-looking, column by column, so that every inner loop runs down contiguous columns.
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let col = &mut rest[j..n];
        for k in 0..j {
            let ck = &done[k * n + j..k * n + n];
            let ajk = ck[0];
            if ajk != 0.0 {
                for (x, l) in col.iter_mut().zip(ck) {
                    *x -= l * ajk;
                }
            }
        }
        let d = col[0];
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        col[0] = d;
        let inv = 1.0 / d;
        for x in &mut col[1..] {
            *x *= inv;
        }
    }
    // Forward: L y = b.
    for k in 0..n {
        let col = &a[k * n..(k + 1) * n];
        let y = b[k] / col[k];
        b[k] = y;
        if y != 0.0 {
            for (bi, l) in b[k + 1..n].iter_mut().zip(&col[k + 1..]) {
                *bi -= l * y;
            }
        }
    }
    // Back: L^T x = y.
    for i in (0..n).rev() {
        let col = &a[i * n..(i + 1) * n];
        let s: Real = col[i + 1..]
            .iter()
            .zip(&b[i + 1..n])
            .map(|(l, x)| l * x)
            .sum();
        b[i] = (b[i] - s) / col[i];
    }
    true
}

/// [`cholesky_solve`] for a fixed size `N`, on arrays (so the loops unroll): solves `A x = b`
/// in place for a symmetric positive definite `A` given by its lower triangle (`a[i][j]`,
/// `j <= i`; the rest is not read), which is overwritten by its Cholesky factor. Returns `false`
/// (leaving `b` unspecified) when `A` is not positive definite to working precision.
#[inline(always)]
pub fn cholesky_solve_fixed<const N: usize>(a: &mut [[Real; N]; N], b: &mut [Real; N]) -> bool {
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return false;
        }
        let d = d.sqrt();
        a[j][j] = d;
        let inv = 1.0 / d;
        for i in j + 1..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s * inv;
        }
    }
    // Forward: L y = b.
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    // Back: L^T x = y.
    for i in (0..N).rev() {
        let mut s = b[i];
        for k in i + 1..N {
            s -= a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
    true
}

/// One-sided Jacobi SVD of the `m x n` matrix `a` (column-major), overwritten with `U * diag(s)`
/// (column `i` is `s_i u_i`); `v` (`n x n`, column-major) receives `V`; `s` the singular values
/// (unsorted). `A = U diag(s) V^T`. Converges to machine precision in a few sweeps for the small
/// matrices of IK. Crate-internal: the solvers size the buffers themselves (`a` at least
/// `m * n`, `v` at least `n * n`, `s` at least `n`), so only the debug build checks them.
pub(crate) fn jacobi_svd(a: &mut [Real], m: usize, n: usize, v: &mut [Real], s: &mut [Real]) {
    debug_assert!(a.len() >= m * n && v.len() >= n * n && s.len() >= n);
    for x in v[..n * n].iter_mut() {
        *x = 0.0;
    }
    for i in 0..n {
        v[i + i * n] = 1.0;
    }
    for _sweep in 0..60 {
        let mut off = 0.0 as Real;
        for p in 0..n {
            for q in p + 1..n {
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for r in 0..m {
                    let x = a[r + p * m];
                    let y = a[r + q * m];
                    alpha += x * x;
                    beta += y * y;
                    gamma += x * y;
                }
                if gamma == 0.0 {
                    continue;
                }
                let scale = (alpha * beta).sqrt();
                if scale == 0.0 {
                    continue;
                }
                off = off.max(gamma.abs() / scale);
                if gamma.abs() <= 1e-15 * scale {
                    continue;
                }
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let t = if zeta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let sn = c * t;
                for r in 0..m {
                    let x = a[r + p * m];
                    let y = a[r + q * m];
                    a[r + p * m] = c * x - sn * y;
                    a[r + q * m] = sn * x + c * y;
                }
                for r in 0..n {
                    let x = v[r + p * n];
                    let y = v[r + q * n];
                    v[r + p * n] = c * x - sn * y;
                    v[r + q * n] = sn * x + c * y;
                }
            }
        }
        if off <= 1e-15 {
            break;
        }
    }
    for i in 0..n {
        let mut norm = 0.0;
        for r in 0..m {
            norm += a[r + i * m] * a[r + i * m];
        }
        s[i] = norm.sqrt();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;
    use nalgebra::DMatrix;

    #[test]
    fn cholesky_solves_spd_systems() {
        let mut rng = Rng::new(9);
        for n in (1..10).chain([31, 64, 70]) {
            let b = DMatrix::from_fn(n + 3, n, |_, _| rng.normal());
            let a = b.transpose() * &b + DMatrix::identity(n, n) * 0.1;
            let x: Vec<Real> = (0..n).map(|_| rng.normal()).collect();
            let rhs = &a * nalgebra::DVector::from_column_slice(&x);
            let mut am = a.as_slice().to_vec();
            let mut r = rhs.as_slice().to_vec();
            assert!(cholesky_solve(&mut am, n, &mut r));
            for i in 0..n {
                assert!((r[i] - x[i]).abs() < 1e-9);
            }
        }
        let mut not_pd = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(&mut not_pd, 2, &mut [1.0, 1.0]));
    }

    #[test]
    fn fixed_cholesky_solves_spd_systems_from_the_lower_triangle() {
        fn check<const N: usize>(rng: &mut Rng) {
            let b = DMatrix::from_fn(N + 1, N, |_, _| rng.normal());
            let a = b.transpose() * &b + DMatrix::identity(N, N) * 0.1;
            let x: Vec<Real> = (0..N).map(|_| rng.normal()).collect();
            let rhs = &a * nalgebra::DVector::from_column_slice(&x);
            // Only the lower triangle is read: garbage above it.
            let mut am = [[Real::NAN; N]; N];
            for i in 0..N {
                for j in 0..=i {
                    am[i][j] = a[(i, j)];
                }
            }
            let mut r = [0.0; N];
            r.copy_from_slice(rhs.as_slice());
            assert!(cholesky_solve_fixed(&mut am, &mut r));
            for i in 0..N {
                assert!((r[i] - x[i]).abs() < 1e-9, "{N}: {} vs {}", r[i], x[i]);
            }
        }
        let mut rng = Rng::new(10);
        for _ in 0..20 {
            check::<1>(&mut rng);
            check::<3>(&mut rng);
            check::<6>(&mut rng);
            check::<7>(&mut rng);
        }
        let mut not_pd = [[1.0, 0.0], [2.0, 1.0]];
        assert!(!cholesky_solve_fixed(&mut not_pd, &mut [1.0, 1.0]));
        let mut nan = [[Real::NAN]];
        assert!(!cholesky_solve_fixed(&mut nan, &mut [1.0]));
    }

    #[test]
    fn jacobi_svd_reconstructs() {
        let mut rng = Rng::new(4);
        for (m, n) in [(6, 7), (6, 3), (3, 3), (12, 20), (6, 1)] {
            let a = DMatrix::from_fn(m, n, |_, _| rng.normal());
            let mut us = a.as_slice().to_vec();
            let mut v = vec![0.0; n * n];
            let mut s = vec![0.0; n];
            jacobi_svd(&mut us, m, n, &mut v, &mut s);
            let us = DMatrix::from_column_slice(m, n, &us);
            let v = DMatrix::from_column_slice(n, n, &v);
            let back = &us * v.transpose();
            assert!((back - &a).abs().max() < 1e-10);
            assert!((v.transpose() * &v - DMatrix::identity(n, n)).abs().max() < 1e-10);
            let mut mine: Vec<f64> = s.clone();
            mine.sort_by(|a, b| b.partial_cmp(a).unwrap());
            let reference = a.clone().svd(false, false).singular_values;
            for i in 0..m.min(n) {
                assert!((mine[i] - reference[i]).abs() < 1e-9);
            }
        }
    }
}
