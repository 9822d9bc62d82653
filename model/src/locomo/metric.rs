//! The per-point local contact moment (seed 001 eqs. 4–9) and the finger contact moment
//! (eq. 10).

use nalgebra::{Point3, Vector3};

use super::cloud::PointCloud;
use super::index::PointIndex;
use super::{LocomoError, LocomoParams};
use rayon::prelude::*;

/// The zero-moment shift vector of point `p` given its neighbourhood `N(p)` (the points within
/// `rho`, `p` included): `zms(p) = mean(N(p)) - p` (seed 001 eq. (9)). An empty neighbourhood
/// gives the zero vector.
pub fn zero_moment_shift(p: &Point3<f64>, neighbours: &[Point3<f64>]) -> Vector3<f64> {
    if neighbours.is_empty() {
        return Vector3::zeros();
    }
    let sum = neighbours
        .iter()
        .fold(Vector3::zeros(), |s, q| s + q.coords);
    sum / neighbours.len() as f64 - p.coords
}

/// The error between the cloud patch and a flat finger pad, whose own zero-moment shift is 0
/// (seed 001 eq. (8)): `e = [zms·n, sqrt(|zms|² - (zms·n)²), 0]`, the normal and tangential
/// parts of the shift.
pub fn zms_error(zms: &Vector3<f64>, normal: &Vector3<f64>) -> Vector3<f64> {
    let along = zms.dot(normal);
    let tangential = (zms.norm_squared() - along * along).max(0.0).sqrt();
    Vector3::new(along, tangential, 0.0)
}

/// The LoCoMo value of an error vector: the Gaussian density of eq. (6) with
/// `Sigma = sigma_var · I3`, divided by its peak `N(0 | 0, Sigma) = ((2π)^n |Sigma|)^(-1/2)`
/// (seed 001 eq. (7)): `C = exp(-1/2 · eᵀ Sigma⁻¹ e)`, in (0, 1].
pub fn locomo_value(error: &Vector3<f64>, sigma_var: f64) -> f64 {
    if !(sigma_var.is_finite() && sigma_var > 0.0) {
        return 0.0;
    }
    (-0.5 * error.norm_squared() / sigma_var).exp()
}

/// The per-point LoCoMo metric `C(p)` for every point of the cloud (seed 001 eqs. (7)–(9)),
/// with the neighbourhood sphere radius `params.rho_m` and `Sigma = params.sigma_var() · I`.
///
/// Errors only on an invalid cloud or parameters; an empty cloud gives an empty vector.
pub fn metric(cloud: &PointCloud, params: &LocomoParams) -> Result<Vec<f64>, LocomoError> {
    cloud.validate()?;
    params.validate()?;
    let index = PointIndex::new(&cloud.points);
    Ok(metric_with_index(cloud, &index, params))
}

/// [`metric`] with a prebuilt index over `cloud.points` (no validation).
pub fn metric_with_index(
    cloud: &PointCloud,
    index: &PointIndex,
    params: &LocomoParams,
) -> Vec<f64> {
    let sigma_var = params.sigma_var();
    // Every point's value is independent of the others': rayon over the points, collected in
    // order (the same values at any thread count).
    (0..cloud.len())
        .into_par_iter()
        .map(|i| point_metric(cloud, index, params.rho_m, sigma_var, i))
        .collect()
}

/// [`metric_with_index`] at the points `at` only (indices into the cloud): the same values
/// there, 0 at every other point. For callers that read `C` at a subset (the contact candidates
/// of the per-point moment).
pub(crate) fn metric_at(
    cloud: &PointCloud,
    index: &PointIndex,
    params: &LocomoParams,
    at: &[usize],
) -> Vec<f64> {
    let sigma_var = params.sigma_var();
    let values: Vec<f64> = at
        .par_iter()
        .map(|&i| point_metric(cloud, index, params.rho_m, sigma_var, i))
        .collect();
    let mut out = vec![0.0; cloud.len()];
    for (&i, v) in at.iter().zip(values) {
        out[i] = v;
    }
    out
}

/// `C` of cloud point `i` (eqs. (7)–(9)): its neighbourhood within `rho_m` summed in the
/// tree's order (fixed for a given cloud, so the sum is reproducible: the same order and sum
/// as collecting `within_unsorted` and folding over it).
fn point_metric(
    cloud: &PointCloud,
    index: &PointIndex,
    rho_m: f64,
    sigma_var: f64,
    i: usize,
) -> f64 {
    let p = &cloud.points[i];
    let mut sum = Vector3::zeros();
    let mut count = 0usize;
    index.visit_within(p, rho_m, |j| {
        sum += cloud.points[j].coords;
        count += 1;
    });
    let zms = if count == 0 {
        Vector3::zeros()
    } else {
        sum / count as f64 - p.coords
    };
    let nn = cloud.normals[i].normalize();
    locomo_value(&zms_error(&zms, &nn), sigma_var)
}

/// The largest number of cloud points a finger pad of `length_m × width_m` can cover on a
/// square grid of spacing `resolution_m`: `Ns = (⌊L/res⌋ + 1)(⌊W/res⌋ + 1)` (the normaliser of
/// seed 001 eq. (10); graspcue's reading of "the maximum number of points in the vicinity").
pub fn pad_point_capacity(length_m: f64, width_m: f64, resolution_m: f64) -> f64 {
    if !(resolution_m > 0.0 && length_m >= 0.0 && width_m >= 0.0) {
        return 1.0;
    }
    let nl = (length_m / resolution_m).floor() + 1.0;
    let nw = (width_m / resolution_m).floor() + 1.0;
    (nl * nw).max(1.0)
}

/// The finger contact moment of seed 001 eq. (10): `C̄ = 1/Ns · Σ C(x_i)` over the cloud points
/// in the pad's vicinity, clamped to [0, 1].
///
/// The pad is the rectangle centred at `contact` spanning `±length/2` along `length_dir` and
/// `±width/2` along `width_dir`; its vicinity is the slab within `depth_m` of the pad plane
/// (normal `length_dir × width_dir`). `metric` is the per-point `C`, indexed like the cloud.
#[allow(clippy::too_many_arguments)]
pub fn pad_contact_moment(
    cloud: &PointCloud,
    index: &PointIndex,
    metric: &[f64],
    contact: &Point3<f64>,
    length_dir: &Vector3<f64>,
    width_dir: &Vector3<f64>,
    length_m: f64,
    width_m: f64,
    depth_m: f64,
    ns: f64,
    scratch: &mut Vec<usize>,
) -> f64 {
    let normal = length_dir.cross(width_dir);
    let hl = 0.5 * length_m;
    let hw = 0.5 * width_m;
    let radius = (hl * hl + hw * hw + depth_m * depth_m).sqrt();
    index.within(contact, radius, scratch);
    let mut sum = 0.0;
    for &j in scratch.iter() {
        let d = cloud.points[j] - contact;
        if d.dot(length_dir).abs() <= hl
            && d.dot(width_dir).abs() <= hw
            && d.dot(&normal).abs() <= depth_m
        {
            sum += metric.get(j).copied().unwrap_or(0.0);
        }
    }
    if ns > 0.0 {
        (sum / ns).clamp(0.0, 1.0)
    } else {
        0.0
    }
}
