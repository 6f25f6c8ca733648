//! Optimal assignment (the Hungarian / Kuhn–Munkres algorithm, O(n³)) with gating.

/// Minimum-cost assignment of rows to columns of a rectangular `rows × cols` cost matrix
/// (row-major). Entries that are not finite, or above `max_cost`, are forbidden. Returns
/// `(row, column)` pairs, each row and column used at most once, sorted by row; rows or columns
/// that cannot be matched within the gate are left out.
///
/// The shortest-augmenting-path formulation with potentials (Kuhn 1955, Munkres 1957, in the
/// compact form of Jonker & Volgenant): forbidden entries get a cost larger than any sum of
/// allowed ones, so an optimal assignment uses as many allowed pairs as possible at minimum
/// total cost, and the forbidden pairs it is forced into are dropped.
pub fn assign(costs: &[f64], rows: usize, cols: usize, max_cost: f64) -> Vec<(usize, usize)> {
    if rows == 0 || cols == 0 || costs.len() != rows * cols {
        return Vec::new();
    }
    let allowed = |c: f64| c.is_finite() && c <= max_cost;
    let max_allowed = costs
        .iter()
        .copied()
        .filter(|&c| allowed(c))
        .fold(0.0f64, |a, c| a.max(c.abs()));
    // Bigger than any assignment made of allowed entries only.
    let big = (max_allowed + 1.0) * (rows.max(cols) as f64 + 1.0) * 2.0;
    // The algorithm needs rows ≤ columns: transpose otherwise.
    let transpose = rows > cols;
    let (n, m) = if transpose {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let cost = |i: usize, j: usize| -> f64 {
        let c = if transpose {
            costs[j * cols + i]
        } else {
            costs[i * cols + j]
        };
        if allowed(c) {
            c
        } else {
            big
        }
    };
    // 1-based potentials and matching, column 0 is a sentinel.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    let mut p = vec![0usize; m + 1]; // p[j]: row matched to column j
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            if j1 == 0 {
                // Cannot happen with finite costs; bail out safely.
                break;
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        // Augment along the path.
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out: Vec<(usize, usize)> = (1..=m)
        .filter(|&j| p[j] != 0)
        .map(|j| {
            if transpose {
                (j - 1, p[j] - 1)
            } else {
                (p[j] - 1, j - 1)
            }
        })
        .filter(|&(r, c)| allowed(costs[r * cols + c]))
        .collect();
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Exhaustive minimum over all partial injections that use as many allowed pairs as
    /// possible (the same objective as `assign`).
    fn brute(costs: &[f64], rows: usize, cols: usize, gate: f64) -> (usize, f64) {
        #[allow(clippy::too_many_arguments)]
        fn rec(
            r: usize,
            rows: usize,
            cols: usize,
            used: &mut Vec<bool>,
            costs: &[f64],
            gate: f64,
            acc: (usize, f64),
            best: &mut (usize, f64),
        ) {
            if r == rows {
                if acc.0 > best.0 || (acc.0 == best.0 && acc.1 < best.1 - 1e-12) {
                    *best = acc;
                }
                return;
            }
            rec(r + 1, rows, cols, used, costs, gate, acc, best);
            for c in 0..cols {
                let x = costs[r * cols + c];
                if !used[c] && x.is_finite() && x <= gate {
                    used[c] = true;
                    rec(
                        r + 1,
                        rows,
                        cols,
                        used,
                        costs,
                        gate,
                        (acc.0 + 1, acc.1 + x),
                        best,
                    );
                    used[c] = false;
                }
            }
        }
        let mut best = (0, 0.0);
        rec(
            0,
            rows,
            cols,
            &mut vec![false; cols],
            costs,
            gate,
            (0, 0.0),
            &mut best,
        );
        best
    }

    #[test]
    fn textbook_example() {
        // Classic 3 × 3: optimum 0→1, 1→0, 2→2 with cost 1 + 2 + 2 = 5.
        let c = [4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0];
        let a = assign(&c, 3, 3, f64::INFINITY);
        assert_eq!(a, vec![(0, 1), (1, 0), (2, 2)]);
    }

    #[test]
    fn gating_and_rectangles() {
        // Row 1 can only take column 0, which row 0 prefers: row 0 must move to column 2.
        let c = [1.0, 9.0, 2.0, 1.5, f64::INFINITY, f64::NAN];
        let a = assign(&c, 2, 3, 5.0);
        assert_eq!(a, vec![(0, 2), (1, 0)]);
        // Transposed shape.
        let ct = [1.0, 1.5, 9.0, f64::INFINITY, 2.0, f64::NAN];
        assert_eq!(assign(&ct, 3, 2, 5.0), vec![(0, 1), (2, 0)]);
        // Nothing allowed.
        assert!(assign(&[7.0, 8.0], 1, 2, 5.0).is_empty());
        assert!(assign(&[], 0, 0, 1.0).is_empty());
        // Malformed input.
        assert!(assign(&[1.0], 2, 2, 1.0).is_empty());
    }

    proptest! {
        #[test]
        fn matches_brute_force(
            rows in 1usize..5, cols in 1usize..5,
            vals in proptest::collection::vec(0.0f64..10.0, 16),
            gate in 2.0f64..12.0,
        ) {
            let c: Vec<f64> = vals[..rows * cols].to_vec();
            let a = assign(&c, rows, cols, gate);
            let (n, total) = brute(&c, rows, cols, gate);
            prop_assert_eq!(a.len(), n);
            let got: f64 = a.iter().map(|&(r, k)| c[r * cols + k]).sum();
            prop_assert!((got - total).abs() < 1e-9, "got {} expected {}", got, total);
            let mut rs: Vec<usize> = a.iter().map(|p| p.0).collect();
            let mut cs: Vec<usize> = a.iter().map(|p| p.1).collect();
            rs.dedup();
            cs.sort_unstable();
            cs.dedup();
            prop_assert_eq!(rs.len(), a.len());
            prop_assert_eq!(cs.len(), a.len());
        }
    }
}
