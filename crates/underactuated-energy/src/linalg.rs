//! A small dense LU factorisation with partial pivoting, in place, for the KKT systems.
//!
//! The systems are tiny (the 6 × 6 constraint Jacobian of the Model O, the 15 × 15 KKT matrix of the
//! three-joint hand) and are factored once per Newton iteration; a hand-written row-major LU on a
//! reused buffer avoids the allocations of a general-purpose decomposition on the hot path.

/// An LU factorisation PA = LU of a square matrix, stored row-major in place.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl Lu {
    /// Resets to an n × n zero matrix.
    pub(crate) fn reset(&mut self, n: usize) {
        self.n = n;
        self.a.clear();
        self.a.resize(n * n, 0.0);
        self.piv.clear();
        self.piv.extend(0..n);
    }

    pub(crate) fn set(&mut self, i: usize, j: usize, v: f64) {
        self.a[i * self.n + j] = v;
    }

    /// Factors in place. Returns false when a pivot is below `1e-14 ×` the largest entry
    /// (numerically singular).
    pub(crate) fn factor(&mut self) -> bool {
        let n = self.n;
        let scale = self.a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !(scale > 0.0 && scale.is_finite()) {
            return false;
        }
        let tiny = 1e-14 * scale;
        for k in 0..n {
            let mut p = k;
            let mut best = self.a[k * n + k].abs();
            for i in k + 1..n {
                let v = self.a[i * n + k].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if !(best > tiny) {
                return false;
            }
            if p != k {
                for j in 0..n {
                    self.a.swap(k * n + j, p * n + j);
                }
                self.piv.swap(k, p);
            }
            let d = self.a[k * n + k];
            for i in k + 1..n {
                let l = self.a[i * n + k] / d;
                self.a[i * n + k] = l;
                if l != 0.0 {
                    for j in k + 1..n {
                        self.a[i * n + j] -= l * self.a[k * n + j];
                    }
                }
            }
        }
        true
    }

    /// Solves A x = b in place (after [`Lu::factor`]); `tmp` is scratch of length n.
    pub(crate) fn solve(&self, b: &mut [f64], tmp: &mut Vec<f64>) {
        let n = self.n;
        tmp.clear();
        tmp.extend(self.piv.iter().map(|&p| b[p]));
        for i in 0..n {
            let mut s = tmp[i];
            for j in 0..i {
                s -= self.a[i * n + j] * tmp[j];
            }
            tmp[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = tmp[i];
            for j in i + 1..n {
                s -= self.a[i * n + j] * tmp[j];
            }
            tmp[i] = s / self.a[i * n + i];
        }
        b[..n].copy_from_slice(&tmp[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_pivoting_system() {
        let m = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        let x = [1.0, -2.0, 0.5];
        let mut lu = Lu::default();
        lu.reset(3);
        let mut b = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                lu.set(i, j, m[i][j]);
                b[i] += m[i][j] * x[j];
            }
        }
        assert!(lu.factor());
        let mut tmp = Vec::new();
        lu.solve(&mut b, &mut tmp);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        lu.reset(2);
        lu.set(0, 0, 1.0);
        lu.set(0, 1, 2.0);
        lu.set(1, 0, 2.0);
        lu.set(1, 1, 4.0);
        assert!(!lu.factor());
    }
}
