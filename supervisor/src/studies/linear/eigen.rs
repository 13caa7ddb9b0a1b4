//! The eigenvalues of a dense real matrix (nalgebra's real Schur form, already a dependency of
//! `vehicle-agent`), the spectral radius, and a sparse copy for products with vectors.

use nalgebra::{Complex, DMatrix, DVector, Schur};

/// Where the spectral radius of a matrix is reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spectrum {
    /// max |lambda| over the eigenvalues.
    pub radius: f64,
    /// An eigenvalue of that modulus (the one with the largest imaginary part among them).
    pub dominant: Complex<f64>,
    /// The size of the matrix whose eigenvalues were computed (after [`without_zero_columns`]).
    pub reduced: usize,
}

/// `m` without the rows and columns of its zero columns, repeatedly: a zero column j makes
/// `m` block triangular with the 1 x 1 block 0 (row and column j moved last), so the
/// eigenvalues of what is left are those of `m` less one 0 each time. The memory the code
/// overwrites before reading (the nu of (19) in the implicit form, a beacon's e_theta) gives
/// such columns.
pub fn without_zero_columns(m: &DMatrix<f64>) -> DMatrix<f64> {
    let mut keep: Vec<usize> = (0..m.ncols()).collect();
    loop {
        let before = keep.len();
        let rows = keep.clone();
        keep.retain(|&j| rows.iter().any(|&i| m[(i, j)] != 0.0));
        if keep.len() == before {
            break;
        }
    }
    DMatrix::from_fn(keep.len(), keep.len(), |i, j| m[(keep[i], keep[j])])
}

/// Every eigenvalue of the square matrix `m`, or `None` if the QR iteration does not converge.
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    assert!(
        m.is_square(),
        "eigenvalues of a {}x{} matrix",
        m.nrows(),
        m.ncols()
    );
    if m.nrows() == 0 {
        return Some(Vec::new());
    }
    // nalgebra's QR iteration can stall at the tightest deflation threshold on clustered
    // eigenvalues (n identical followers give n-fold clusters); the first threshold that
    // converges is taken, each a few hundred ulps looser than the last
    [1e-14, 1e-12, 1e-10].iter().find_map(|&eps| {
        let schur = Schur::try_new(m.clone(), eps, 1000 * m.nrows())?;
        Some(schur.complex_eigenvalues().iter().copied().collect())
    })
}

/// The spectral radius of `m` (zero columns removed first, [`without_zero_columns`]).
pub fn spectral_radius(m: &DMatrix<f64>) -> Option<Spectrum> {
    let r = without_zero_columns(m);
    let ev = eigenvalues(&r)?;
    let mut best = Spectrum {
        radius: 0.0,
        dominant: Complex::new(0.0, 0.0),
        reduced: r.nrows(),
    };
    for z in ev {
        let a = z.norm();
        // ties (a conjugate pair) resolved to the positive imaginary part, within rounding
        if a > best.radius * (1.0 + 1e-12)
            || (a >= best.radius * (1.0 - 1e-12) && z.im > best.dominant.im)
        {
            best.radius = best.radius.max(a);
            best.dominant = z;
        }
    }
    Some(best)
}

/// A matrix kept as its non-zero entries by row, for repeated products with vectors.
#[derive(Debug, Clone)]
pub struct Sparse {
    rows: usize,
    start: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
}

impl Sparse {
    pub fn new(m: &DMatrix<f64>) -> Self {
        let mut s = Sparse {
            rows: m.nrows(),
            start: Vec::with_capacity(m.nrows() + 1),
            col: Vec::new(),
            val: Vec::new(),
        };
        for i in 0..m.nrows() {
            s.start.push(s.col.len());
            for j in 0..m.ncols() {
                if m[(i, j)] != 0.0 {
                    s.col.push(j);
                    s.val.push(m[(i, j)]);
                }
            }
        }
        s.start.push(s.col.len());
        s
    }

    /// `out = self x`.
    pub fn mul_into(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        for i in 0..self.rows {
            let mut acc = 0.0;
            for p in self.start[i]..self.start[i + 1] {
                acc += self.val[p] * x[self.col[p]];
            }
            out[i] = acc;
        }
    }

    pub fn nonzeros(&self) -> usize {
        self.val.len()
    }
}

// Tolerances: eigenvalues of well-conditioned matrices of order <= 40 by a backward-stable QR
// iteration are within a few hundred ulps of the exact ones; 1e-10 leaves room. The Jordan
// block's are the exception, written next to it.
#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn a_rotation_scaled_by_r_has_spectral_radius_r_and_its_angle() {
        for (r, phi) in [(0.9, 0.3), (1.05, 2.0), (0.5, std::f64::consts::FRAC_PI_2)] {
            let m = DMatrix::from_row_slice(
                2,
                2,
                &[r * phi.cos(), -r * phi.sin(), r * phi.sin(), r * phi.cos()],
            );
            let s = spectral_radius(&m).expect("converges");
            assert!(close(s.radius, r, 1e-12), "{r} {phi}: {}", s.radius);
            assert!(close(s.dominant.re, r * phi.cos(), 1e-12));
            assert!(
                close(s.dominant.im, r * phi.sin(), 1e-12),
                "{:?}",
                s.dominant
            );
        }
    }

    #[test]
    fn a_companion_matrix_has_the_roots_of_its_polynomial() {
        // (z - 0.5)(z + 0.8)(z - 1.1)(z^2 + 0.25) = z^5 - 0.8 z^4 - 0.47 z^3 + 0.24 z^2 - 0.1175 z + 0.11
        let roots = [0.5, -0.8, 1.1];
        let mut poly = vec![1.0]; // highest power first
        let mul = |p: &Vec<f64>, q: &[f64]| {
            let mut out = vec![0.0; p.len() + q.len() - 1];
            for (i, a) in p.iter().enumerate() {
                for (j, b) in q.iter().enumerate() {
                    out[i + j] += a * b;
                }
            }
            out
        };
        for r in roots {
            poly = mul(&poly, &[1.0, -r]);
        }
        poly = mul(&poly, &[1.0, 0.0, 0.25]);
        let n = poly.len() - 1;
        let m = DMatrix::from_fn(n, n, |i, j| {
            if i == 0 {
                -poly[j + 1]
            } else if j + 1 == i {
                1.0
            } else {
                0.0
            }
        });
        let mut ev = eigenvalues(&m).expect("converges");
        ev.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        let expected = [(-0.8, 0.0), (0.0, -0.5), (0.0, 0.5), (0.5, 0.0), (1.1, 0.0)];
        for (z, (re, im)) in ev.iter().zip(expected) {
            assert!(
                close(z.re, re, 1e-10) && close(z.im, im, 1e-10),
                "{z} vs {re} {im}"
            );
        }
        let s = spectral_radius(&m).expect("converges");
        assert!(close(s.radius, 1.1, 1e-10) && s.dominant.im == 0.0);
    }

    #[test]
    fn a_jordan_block_keeps_its_eigenvalue_and_zero_columns_only_remove_zeros() {
        // a 4 x 4 Jordan block of 0.97: perturbation theory allows eps^(1/4) ~ 1e-4 error
        let mut m = DMatrix::<f64>::zeros(6, 6);
        for i in 0..4 {
            m[(i, i)] = 0.97;
            if i + 1 < 4 {
                m[(i, i + 1)] = 1.0;
            }
        }
        // two more states that nothing reads (zero columns) but that read the others
        m[(4, 0)] = 3.0;
        m[(5, 4)] = -2.0;
        let r = without_zero_columns(&m);
        assert_eq!(r.nrows(), 4);
        let s = spectral_radius(&m).expect("converges");
        assert!(close(s.radius, 0.97, 1e-3), "{}", s.radius);
        assert_eq!(s.reduced, 4);
        // a random-looking dense 40 x 40: the spectral radius is at most every induced norm
        // and at least |trace| / n, and it is the limit of ||m^k||^(1/k)
        let m = DMatrix::from_fn(40, 40, |i, j| ((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.45);
        let s = spectral_radius(&m).expect("converges");
        let norm1 = (0..40)
            .map(|j| (0..40).map(|i| m[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        assert!(s.radius <= norm1 && s.radius >= m.trace().abs() / 40.0);
        let mut p = m.clone();
        for _ in 0..7 {
            p = &p * &p; // m^128
        }
        let k = 128.0;
        let limit = p.norm().powf(1.0 / k);
        // ||m^k||^(1/k) = rho (C k^(d-1))^(1/k): within 5% at k = 128 for a small constant
        assert!(
            (limit / s.radius - 1.0).abs() < 0.05,
            "{limit} vs {}",
            s.radius
        );
    }

    #[test]
    fn the_sparse_copy_multiplies_like_the_dense_matrix() {
        let m = DMatrix::from_fn(7, 7, |i, j| {
            if (i + 2 * j) % 3 == 0 {
                (i + j) as f64
            } else {
                0.0
            }
        });
        let x = DVector::from_fn(7, |i, _| 1.0 / (1.0 + i as f64));
        let s = Sparse::new(&m);
        let mut out = DVector::zeros(7);
        s.mul_into(&x, &mut out);
        assert_eq!(out, &m * &x);
        assert!(s.nonzeros() < 49);
    }
}
