//! Point clouds with unit normals and per-point labels, and deterministic voxel downsampling.

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};

use super::LocomoError;

/// What a cloud point lies on.
///
/// Ordered (derive `Ord`) so that outputs keyed by label are deterministic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Label {
    /// No label (e.g. a cloud built from raw points).
    Unknown,
    /// The table plane.
    Table,
    /// A scene shape without an object id (an obstacle).
    Obstacle,
    /// A graspable object, by its id.
    Object(usize),
}

impl Label {
    /// The object id, when the label is an object.
    pub fn object_id(self) -> Option<usize> {
        match self {
            Label::Object(id) => Some(id),
            _ => None,
        }
    }
}

/// A point cloud in the world frame: `points[i]` has unit normal `normals[i]` and label
/// `labels[i]`. The three vectors always have the same length when built by this crate; a cloud
/// assembled by hand is checked by [`PointCloud::validate`] before any algorithm uses it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<Point3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    pub labels: Vec<Label>,
}

impl PointCloud {
    /// Appends points on the six faces of an axis-aligned box (centre `center_m`, half extents
    /// `half_extents_m`), on cell-centred grids of spacing about `spacing_m` (no point lies on
    /// an edge), with outward unit normals: a synthetic object cloud for tests, benchmarks and
    /// gripper studies. Faces in axis order x, y, z; per axis the -side first.
    pub fn push_box_faces(
        &mut self,
        center_m: Vector3<f64>,
        half_extents_m: Vector3<f64>,
        spacing_m: f64,
        label: Label,
    ) {
        let (c, h, s) = (center_m, half_extents_m, spacing_m);
        for axis in 0..3 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let nu = ((2.0 * h[u] / s).round() as usize).max(1);
            let nv = ((2.0 * h[v] / s).round() as usize).max(1);
            for sign in [-1.0, 1.0] {
                for iu in 0..nu {
                    for iv in 0..nv {
                        let mut p = Vector3::zeros();
                        p[axis] = sign * h[axis];
                        p[u] = -h[u] + (iu as f64 + 0.5) * 2.0 * h[u] / nu as f64;
                        p[v] = -h[v] + (iv as f64 + 0.5) * 2.0 * h[v] / nv as f64;
                        let mut n = Vector3::zeros();
                        n[axis] = sign;
                        self.push(Point3::from(c + p), n, label);
                    }
                }
            }
        }
    }

    /// An empty cloud.
    pub fn new() -> Self {
        Self::default()
    }

    /// A cloud from points and normals, every point labelled `label`. Normals are normalised;
    /// mismatched lengths, non-finite values or zero normals are an error.
    pub fn from_points_normals(
        points: Vec<Point3<f64>>,
        normals: Vec<Vector3<f64>>,
        label: Label,
    ) -> Result<Self, LocomoError> {
        let labels = vec![label; points.len()];
        let mut cloud = PointCloud {
            points,
            normals,
            labels,
        };
        cloud.validate()?;
        for n in &mut cloud.normals {
            *n = n.normalize();
        }
        Ok(cloud)
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Appends one point. The normal is stored as given (callers pass unit normals).
    pub fn push(&mut self, point: Point3<f64>, normal: Vector3<f64>, label: Label) {
        self.points.push(point);
        self.normals.push(normal);
        self.labels.push(label);
    }

    /// Appends every point of `other` (merging views).
    pub fn extend_from(&mut self, other: &PointCloud) {
        self.points.extend_from_slice(&other.points);
        self.normals.extend_from_slice(&other.normals);
        self.labels.extend_from_slice(&other.labels);
    }

    /// Checks the invariants every algorithm relies on: equal lengths, finite coordinates,
    /// normals of (nearly) unit length (|n| within 1e-6 of 1 after the caller's normalisation,
    /// or any non-zero finite normal when `from_points_normals` normalises it).
    pub fn validate(&self) -> Result<(), LocomoError> {
        if self.points.len() != self.normals.len() || self.points.len() != self.labels.len() {
            return Err(LocomoError::LengthMismatch {
                points: self.points.len(),
                normals: self.normals.len(),
                labels: self.labels.len(),
            });
        }
        for (i, (p, n)) in self.points.iter().zip(&self.normals).enumerate() {
            if !p.coords.iter().all(|v| v.is_finite()) || !n.iter().all(|v| v.is_finite()) {
                return Err(LocomoError::NonFinitePoint { index: i });
            }
            if n.norm() < 1e-12 {
                return Err(LocomoError::ZeroNormal { index: i });
            }
        }
        Ok(())
    }

    /// The sub-cloud of the given indices, in the given order.
    pub fn select(&self, indices: &[usize]) -> PointCloud {
        let mut out = PointCloud::new();
        for &i in indices {
            if i < self.len() {
                out.push(self.points[i], self.normals[i], self.labels[i]);
            }
        }
        out
    }

    /// Keeps the points for which `keep(point, label)` is true, in order.
    pub fn retain(&mut self, mut keep: impl FnMut(&Point3<f64>, Label) -> bool) {
        let mut out = PointCloud::new();
        for i in 0..self.len() {
            if keep(&self.points[i], self.labels[i]) {
                out.push(self.points[i], self.normals[i], self.labels[i]);
            }
        }
        *self = out;
    }
}

/// Integer voxel key of `p` for cubic voxels of edge `voxel_m`, anchored at the world origin.
fn voxel_key(p: &Point3<f64>, voxel_m: f64) -> [i64; 3] {
    [
        (p.x / voxel_m).floor() as i64,
        (p.y / voxel_m).floor() as i64,
        (p.z / voxel_m).floor() as i64,
    ]
}

/// Voxel-grid downsampling: one output point per (voxel, label), the mean of the voxel's
/// points, with the normalised sum of their normals (if the normals cancel out, the first
/// point's normal). Points of different labels are never averaged together, so objects stay
/// separate where they touch. Output order: ascending (voxel key, label), deterministic.
///
/// `voxel_m` must be finite and positive; otherwise the cloud is returned unchanged (a
/// non-positive voxel means "no downsampling").
pub fn voxel_downsample(cloud: &PointCloud, voxel_m: f64) -> PointCloud {
    if !(voxel_m.is_finite() && voxel_m > 0.0) {
        return cloud.clone();
    }
    struct Acc {
        sum_p: Vector3<f64>,
        sum_n: Vector3<f64>,
        first_n: Vector3<f64>,
        count: usize,
    }
    let mut cells: BTreeMap<([i64; 3], Label), Acc> = BTreeMap::new();
    let n = cloud
        .points
        .len()
        .min(cloud.normals.len())
        .min(cloud.labels.len());
    for i in 0..n {
        let p = &cloud.points[i];
        let key = (voxel_key(p, voxel_m), cloud.labels[i]);
        let acc = cells.entry(key).or_insert(Acc {
            sum_p: Vector3::zeros(),
            sum_n: Vector3::zeros(),
            first_n: cloud.normals[i],
            count: 0,
        });
        acc.sum_p += p.coords;
        acc.sum_n += cloud.normals[i];
        acc.count += 1;
    }
    let mut out = PointCloud::new();
    for ((_, label), acc) in cells {
        let p = Point3::from(acc.sum_p / acc.count as f64);
        let norm = acc.sum_n.norm();
        let nrm = if norm > 1e-9 {
            acc.sum_n / norm
        } else {
            let f = acc.first_n.norm();
            if f > 0.0 {
                acc.first_n / f
            } else {
                acc.first_n
            }
        };
        out.push(p, nrm, label);
    }
    out
}

/// One representative point index per voxel (the point nearest the voxel's mean, ties to the
/// lowest index), ascending by index. Used to pick contact candidates at the method's
/// resolution while the metric and collision checks keep the full cloud.
pub fn voxel_representatives(cloud: &PointCloud, voxel_m: f64) -> Vec<usize> {
    let n = cloud.len();
    if !(voxel_m.is_finite() && voxel_m > 0.0) {
        return (0..n).collect();
    }
    let mut cells: BTreeMap<([i64; 3], Label), Vec<usize>> = BTreeMap::new();
    for i in 0..n {
        cells
            .entry((voxel_key(&cloud.points[i], voxel_m), cloud.labels[i]))
            .or_default()
            .push(i);
    }
    let mut reps: Vec<usize> = cells
        .values()
        .map(|idx| {
            let mean = idx
                .iter()
                .fold(Vector3::zeros(), |s, &i| s + cloud.points[i].coords)
                / idx.len() as f64;
            let mut best = idx[0];
            let mut best_d = f64::INFINITY;
            for &i in idx {
                let d = (cloud.points[i].coords - mean).norm_squared();
                if d < best_d {
                    best_d = d;
                    best = i;
                }
            }
            best
        })
        .collect();
    reps.sort_unstable();
    reps
}
