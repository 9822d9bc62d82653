//! The spatial index: a k-d tree (kiddo) over cloud points, built once per cloud and reused by
//! the metric, the pair search and the collision checks.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Point3;

/// A k-d tree over a point set. Queries return indices into the slice it was built from.
pub struct PointIndex {
    tree: Option<ImmutableKdTree<f64, 3>>,
    /// The points, kept only when the tree could not be built (queries then scan linearly).
    fallback: Vec<[f64; 3]>,
    len: usize,
}

impl PointIndex {
    /// Builds the tree. Points must be finite (callers validate the cloud first); an empty set
    /// or one with a non-finite point gives an index that answers every query with nothing.
    /// Should the tree fail to build, queries fall back to a linear scan (same answers).
    pub fn new(points: &[Point3<f64>]) -> Self {
        let finite = points
            .iter()
            .all(|p| p.coords.iter().all(|v| v.is_finite()));
        if points.is_empty() || !finite || points.len() >= u32::MAX as usize {
            return PointIndex {
                tree: None,
                fallback: Vec::new(),
                len: points.len(),
            };
        }
        let entries: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        match ImmutableKdTree::new_from_slice(&entries) {
            Ok(tree) => PointIndex {
                tree: Some(tree),
                fallback: Vec::new(),
                len: points.len(),
            },
            Err(_) => PointIndex {
                tree: None,
                fallback: entries,
                len: points.len(),
            },
        }
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Indices of the points within `radius` (inclusive) of `center`, appended to `out` in
    /// ascending index order (`out` is cleared first).
    pub fn within(&self, center: &Point3<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        self.within_unsorted(center, radius, out);
        out.sort_unstable();
    }

    /// As [`PointIndex::within`] but in the tree's order (deterministic for a given tree, but
    /// not sorted; the same for the same point set, so sums over it are reproducible).
    pub fn within_unsorted(&self, center: &Point3<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        if !(radius.is_finite() && radius >= 0.0 && center.coords.iter().all(|v| v.is_finite())) {
            return;
        }
        let q = [center.x, center.y, center.z];
        let Some(tree) = &self.tree else {
            let r2 = radius * radius;
            out.extend(self.fallback.iter().enumerate().filter_map(|(i, p)| {
                let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                (d2 <= r2).then_some(i)
            }));
            return;
        };
        let found = tree
            .query(&q)
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .execute();
        out.extend(found.iter().map(|r| r.item as usize));
    }

    /// Calls `f` with the index of every point within `radius` (inclusive) of `center`, in
    /// the same order as [`PointIndex::within_unsorted`] lists them, without collecting them.
    pub fn visit_within(&self, center: &Point3<f64>, radius: f64, mut f: impl FnMut(usize)) {
        if !(radius.is_finite() && radius >= 0.0 && center.coords.iter().all(|v| v.is_finite())) {
            return;
        }
        let q = [center.x, center.y, center.z];
        let Some(tree) = &self.tree else {
            let r2 = radius * radius;
            for (i, p) in self.fallback.iter().enumerate() {
                let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                if d2 <= r2 {
                    f(i);
                }
            }
            return;
        };
        tree.query(&q)
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .visit(|r| f(r.item as usize));
    }
}
