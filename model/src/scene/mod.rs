//! The world of seed 000 §II.A: a table, convex obstacles `A x <= b`, rigid objects made of
//! boxes and cylinders with a centre-of-mass frame, and the object's post-grasp trajectory.
//!
//! - [`Polytope`]: a convex region as outward unit normals `a_h` and offsets `b_h`, from a box
//!   or from the convex hull of points; it keeps its vertices for the exact contact checks.
//! - [`Object`]: a rigid union of [`Part`]s given in the object's CoM frame `F_c`.
//! - [`trajectory`]: SE(3) waypoints joined by minimum-jerk segments, `^r x_c(t)`.

pub mod trajectory;

use nalgebra::{Isometry3, Point3, Vector3};
use thiserror::Error;

/// Errors building scene values from user numbers.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SceneError {
    #[error("{what}: {problem}")]
    Invalid { what: String, problem: String },
}

fn invalid(what: &str, problem: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        what: what.to_string(),
        problem: problem.into(),
    }
}

/// A convex polytope `{x : a_h · x <= b_h for every face h}` in the world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Polytope {
    /// Outward unit normals `a_h`.
    pub normals: Vec<Vector3<f64>>,
    /// Offsets `b_h` (m), so that `a_h · x - b_h` is the signed distance to face h's plane.
    pub offsets: Vec<f64>,
    /// The polytope's vertices (world frame), for contact checks and drawing.
    pub vertices: Vec<Point3<f64>>,
}

impl Polytope {
    /// A box of half extents `half_extents_m` at `world_from_box`.
    pub fn from_box(
        world_from_box: &Isometry3<f64>,
        half_extents_m: &Vector3<f64>,
    ) -> Result<Polytope, SceneError> {
        if !(half_extents_m.iter().all(|h| h.is_finite() && *h > 0.0)) {
            return Err(invalid("box", "half extents must be finite and positive"));
        }
        let r = world_from_box.rotation.to_rotation_matrix();
        let c = world_from_box.translation.vector;
        let mut normals = Vec::with_capacity(6);
        let mut offsets = Vec::with_capacity(6);
        for axis in 0..3 {
            let n: Vector3<f64> = r.matrix().column(axis).into_owned();
            for sign in [1.0, -1.0] {
                let a = n * sign;
                normals.push(a);
                offsets.push(a.dot(&c) + half_extents_m[axis]);
            }
        }
        let mut vertices = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let local = Point3::new(
                        sx * half_extents_m.x,
                        sy * half_extents_m.y,
                        sz * half_extents_m.z,
                    );
                    vertices.push(world_from_box * local);
                }
            }
        }
        Ok(Polytope {
            normals,
            offsets,
            vertices,
        })
    }

    /// The convex hull of a point set (at least 4 points, not coplanar). Coplanar hull
    /// triangles are merged into one face.
    pub fn from_hull(points: &[Point3<f64>]) -> Result<Polytope, SceneError> {
        if points.len() < 4 {
            return Err(invalid(
                "hull",
                format!("needs at least 4 points, got {}", points.len()),
            ));
        }
        if points
            .iter()
            .any(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return Err(invalid("hull", "points must be finite"));
        }
        let (verts, tris) = parry3d_f64::transformation::convex_hull(points);
        if tris.len() < 4 {
            return Err(invalid("hull", "the points are coplanar or degenerate"));
        }
        let centroid =
            verts.iter().fold(Vector3::zeros(), |acc, p| acc + p.coords) / verts.len() as f64;
        let mut normals: Vec<Vector3<f64>> = Vec::new();
        let mut offsets: Vec<f64> = Vec::new();
        for t in &tris {
            let (a, b, c) = (
                verts[t[0] as usize],
                verts[t[1] as usize],
                verts[t[2] as usize],
            );
            let n = (b - a).cross(&(c - a));
            if n.norm() < 1e-12 {
                continue;
            }
            let mut n = n.normalize();
            if n.dot(&(a.coords - centroid)) < 0.0 {
                n = -n;
            }
            let off = n.dot(&a.coords);
            let dup = normals
                .iter()
                .zip(&offsets)
                .any(|(m, o)| m.dot(&n) > 1.0 - 1e-9 && (o - off).abs() < 1e-9);
            if !dup {
                normals.push(n);
                offsets.push(off);
            }
        }
        if normals.len() < 4 {
            return Err(invalid("hull", "the points are coplanar or degenerate"));
        }
        Ok(Polytope {
            normals,
            offsets,
            vertices: verts,
        })
    }

    /// Signed plane distances `d_hat_h = a_h · p - b_h` (positive outside face h).
    #[inline]
    pub fn plane_distances<'a>(&'a self, p: &'a Vector3<f64>) -> impl Iterator<Item = f64> + 'a {
        self.normals
            .iter()
            .zip(&self.offsets)
            .map(move |(a, b)| a.dot(p) - b)
    }

    /// Whether `p` is inside or on the polytope.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        self.plane_distances(p).all(|d| d <= 0.0)
    }

    /// Euclidean distance from `p` to the polytope (0 inside), exact via parry.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        match self.parry_shape() {
            Some(shape) => {
                use parry3d_f64::query::PointQuery;
                shape.distance_to_local_point(&Point3::from(*p), true)
            }
            None => f64::INFINITY,
        }
    }

    /// The polytope as a parry convex polyhedron (world frame), for exact queries.
    pub fn parry_shape(&self) -> Option<parry3d_f64::shape::ConvexPolyhedron> {
        parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&self.vertices)
    }
}

/// A named obstacle.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    pub name: String,
    pub polytope: Polytope,
}

/// One solid part of an object, in the object's CoM frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Part {
    Box {
        com_from_part: Isometry3<f64>,
        half_extents_m: Vector3<f64>,
    },
    /// A cylinder whose axis is the part frame's z axis.
    Cylinder {
        com_from_part: Isometry3<f64>,
        radius_m: f64,
        half_height_m: f64,
    },
}

impl Part {
    pub fn com_from_part(&self) -> &Isometry3<f64> {
        match self {
            Part::Box { com_from_part, .. } | Part::Cylinder { com_from_part, .. } => com_from_part,
        }
    }

    /// The part as a parry shape (in the part frame).
    pub fn parry_shape(&self) -> parry3d_f64::shape::SharedShape {
        use parry3d_f64::shape::SharedShape;
        match self {
            Part::Box { half_extents_m, .. } => {
                SharedShape::cuboid(half_extents_m.x, half_extents_m.y, half_extents_m.z)
            }
            Part::Cylinder {
                radius_m,
                half_height_m,
                ..
            } => {
                // parry's cylinder axis is y; rotate at the boundary in `world_from_part`.
                SharedShape::cylinder(*half_height_m, *radius_m)
            }
        }
    }

    /// `part_from_shape`: the fixed rotation taking parry's shape frame to ours (the cylinder's
    /// axis is y in parry and z here).
    pub fn part_from_parry(&self) -> Isometry3<f64> {
        match self {
            Part::Box { .. } => Isometry3::identity(),
            Part::Cylinder { .. } => {
                Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2)
            }
        }
    }
}

/// A rigid object: a union of parts with a centre-of-mass frame `F_c`.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    /// `^r x_c` at rest, before the task moves it.
    pub world_from_com: Isometry3<f64>,
    pub parts: Vec<Part>,
}

/// The table: its top surface is the plane z = `height_m`; the rectangle is for drawing.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub height_m: f64,
    /// Centre of the top surface rectangle (x, y), m.
    pub center_xy_m: [f64; 2],
    /// Size of the top surface (x, y), m.
    pub size_xy_m: [f64; 2],
}

/// The static world.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub table: Table,
    pub obstacles: Vec<Obstacle>,
    pub objects: Vec<Object>,
}

impl Scene {
    /// The shapes a camera sees: every object part (labelled with its object index) at the
    /// objects' rest poses, and every obstacle (unlabelled). The table is separate (a plane).
    pub fn camera_shapes(&self) -> Vec<crate::camera::SceneShape> {
        let mut shapes = Vec::new();
        for (i, o) in self.objects.iter().enumerate() {
            for p in &o.parts {
                shapes.push(crate::camera::SceneShape {
                    object_id: Some(i),
                    world_from_shape: o.world_from_com * p.com_from_part() * p.part_from_parry(),
                    shape: p.parry_shape(),
                });
            }
        }
        for ob in &self.obstacles {
            if let Some(poly) = ob.polytope.parry_shape() {
                shapes.push(crate::camera::SceneShape {
                    object_id: None,
                    world_from_shape: Isometry3::identity(),
                    shape: parry3d_f64::shape::SharedShape::new(poly),
                });
            }
        }
        shapes
    }

    /// `(object index, world_from_com)` of every object at rest.
    pub fn object_frames(&self) -> Vec<(usize, Isometry3<f64>)> {
        self.objects
            .iter()
            .enumerate()
            .map(|(i, o)| (i, o.world_from_com))
            .collect()
    }

    /// The index of the object named `name`.
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }
}
