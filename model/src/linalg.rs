//! Small dense solves for the per-tick loops.
//!
//! [`Cholesky`] factors an N×N symmetric positive-definite matrix and solves with it:
//! [`Cholesky6`] for `J Jᵀ` and `J Jᵀ + λ² I` of the IK and of eq. (4)'s `J⁺`, `Cholesky<7>` for
//! the Panda's mass matrix in `panda::reference::forward_dynamics`. It performs exactly the floating-point
//! operations of nalgebra 0.34's `cholesky()` followed by `Cholesky::solve`, in the same order,
//! so its results are bit-identical (the tests check this on random and rank-deficient matrices
//! for N = 6 and 7); it only drops the generic code's dynamic views and bounds, which cost more
//! than the arithmetic at this size. (nalgebra's `dotc` sums views shorter than 8 in row order,
//! which the back substitution reproduces: N ≤ 8.)

use nalgebra::{SMatrix, SVector};

/// The lower Cholesky factor `L` of an N×N SPD matrix `A = L Lᵀ`, N ≤ 8.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cholesky<const N: usize> {
    /// `l[j][i] = L(i, j)` for `i >= j` (column-major, as nalgebra stores it); the strict upper
    /// part is never read.
    l: [[f64; N]; N],
}

/// The 6×6 factor of the IK and of eq. (4).
pub type Cholesky6 = Cholesky<6>;

impl<const N: usize> Cholesky<N> {
    const SMALL: () = assert!(N <= 8, "nalgebra sums longer views in another order");

    /// Factor `a`, reading its lower triangle. `None` when a pivot is zero, negative or NaN
    /// (exactly when nalgebra's `cholesky()` returns `None`).
    #[inline]
    pub fn new(a: &SMatrix<f64, N, N>) -> Option<Cholesky<N>> {
        #[allow(clippy::let_unit_value)]
        let () = Self::SMALL;
        let mut l = [[0.0; N]; N];
        for (j, column) in l.iter_mut().enumerate() {
            for (i, v) in column.iter_mut().enumerate().skip(j) {
                *v = a[(i, j)];
            }
        }
        for j in 0..N {
            // Column j minus L(j, k) · column k over rows j.., for every earlier column k
            // (nalgebra's `axpy(-L(j,k), col_k, 1)`: `-L(j,k)·x·1 + 1·y`, which is `y - L(j,k)·x`).
            for k in 0..j {
                let f = l[k][j];
                let (done, rest) = l.split_at_mut(j);
                let col_k = &done[k];
                let col_j = &mut rest[0];
                for i in j..N {
                    col_j[i] -= f * col_k[i];
                }
            }
            let diag = l[j][j];
            // nalgebra: `None` if the pivot is 0, else `try_sqrt` (`None` unless `>= 0`): so
            // `None` unless it is positive (NaN included).
            let denom = if diag > 0.0 {
                diag.sqrt()
            } else {
                return None;
            };
            l[j][j] = denom;
            for v in l[j].iter_mut().skip(j + 1) {
                *v /= denom;
            }
        }
        Some(Cholesky { l })
    }

    /// Solve `A x = b`: `L y = b` forward, then `Lᵀ x = y` backward (nalgebra's `solve`).
    #[inline]
    pub fn solve(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        let l = &self.l;
        let mut x = [0.0; N];
        x.copy_from_slice(b.as_slice());
        for i in 0..N {
            let coeff = x[i] / l[i][i];
            x[i] = coeff;
            for r in i + 1..N {
                x[r] -= coeff * l[i][r];
            }
        }
        for i in (0..N).rev() {
            // nalgebra's `dotc` on a view shorter than 8: `0 + Σ` in row order.
            let mut dot = 0.0;
            for r in i + 1..N {
                dot += l[i][r] * x[r];
            }
            x[i] = (x[i] - dot) / l[i][i];
        }
        SVector::from_column_slice(&x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix6, Vector6};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn same_bits(a: &Vector6<f64>, b: &Vector6<f64>) -> bool {
        a.iter()
            .zip(b.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// Ours against nalgebra's, bit for bit, on `A = J Jᵀ (+ λ² I)` for random 6×7 `J`, with
    /// some columns zeroed (the IK's frozen joints, rank-deficient `J`), and on indefinite and
    /// NaN matrices.
    #[test]
    fn bit_identical_to_nalgebra() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut factored = 0;
        for case in 0..20_000 {
            let mut jac = SMatrix::<f64, 6, 7>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let zeroed = case % 4;
            for _ in 0..zeroed {
                let c = rng.random_range(0..7);
                jac.column_mut(c).fill(0.0);
            }
            let mut a: Matrix6<f64> = jac * jac.transpose();
            match case % 5 {
                0 => a += Matrix6::identity() * rng.random_range(0.0..1e-3),
                1 => a[(3, 3)] -= rng.random_range(0.0..2.0),
                2 if case % 997 == 2 => a[(2, 1)] = f64::NAN,
                _ => {}
            }
            let b = Vector6::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let ours = Cholesky6::new(&a);
            let theirs = a.cholesky();
            assert_eq!(ours.is_some(), theirs.is_some(), "case {case}: {a}");
            if let (Some(o), Some(t)) = (ours, theirs) {
                factored += 1;
                let (x, y) = (o.solve(&b), t.solve(&b));
                assert!(same_bits(&x, &y), "case {case}: {x} vs {y}");
            }
        }
        assert!(factored > 10_000, "{factored}");
    }

    /// `Cholesky<7>` against nalgebra's on the Panda's mass matrices (plus an added inertia,
    /// as `forward_dynamics` takes) and on random SPD, indefinite and NaN 7×7 matrices.
    #[test]
    fn bit_identical_to_nalgebra_7x7() {
        use crate::panda::{crba, Data, Model};
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut factored = 0;
        for case in 0..20_000 {
            let mut a: SMatrix<f64, 7, 7> = if case % 2 == 0 {
                let q = SVector::<f64, 7>::from_fn(|i, _| {
                    rng.random_range(model.q_min_rad[i]..model.q_max_rad[i])
                });
                crba(&model, &mut data, &q)
            } else {
                let b = SMatrix::<f64, 7, 9>::from_fn(|_, _| rng.random_range(-1.0..1.0));
                b * b.transpose()
            };
            match case % 6 {
                0 => a += SMatrix::<f64, 7, 7>::identity() * rng.random_range(0.0..0.1),
                1 => a[(4, 4)] -= rng.random_range(0.0..3.0),
                2 if case % 997 == 2 => a[(5, 2)] = f64::NAN,
                _ => {}
            }
            let b = SVector::<f64, 7>::from_fn(|_, _| rng.random_range(-50.0..50.0));
            let ours = Cholesky::<7>::new(&a);
            let theirs = a.cholesky();
            assert_eq!(ours.is_some(), theirs.is_some(), "case {case}: {a}");
            if let (Some(o), Some(t)) = (ours, theirs) {
                factored += 1;
                let (x, y) = (o.solve(&b), t.solve(&b));
                let same = x
                    .iter()
                    .zip(y.iter())
                    .all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "case {case}: {x} vs {y}");
            }
        }
        assert!(factored > 10_000, "{factored}");
    }
}
