//! `/scene/markers` as Rerun shapes, and the grasp candidates' arrows and classes.

use super::*;

#[derive(Default)]
pub(super) struct Shapes {
    pub(super) box_centers: Vec<[f32; 3]>,
    pub(super) box_half_sizes: Vec<[f32; 3]>,
    pub(super) box_rotations: Vec<rerun::components::RotationQuat>,
    pub(super) box_colors: Vec<rerun::Color>,
    pub(super) cyl_centers: Vec<[f32; 3]>,
    pub(super) cyl_lengths: Vec<f32>,
    pub(super) cyl_radii: Vec<f32>,
    pub(super) cyl_rotations: Vec<rerun::components::RotationQuat>,
    pub(super) cyl_colors: Vec<rerun::Color>,
    pub(super) ell_centers: Vec<[f32; 3]>,
    pub(super) ell_half_sizes: Vec<[f32; 3]>,
    pub(super) ell_rotations: Vec<rerun::components::RotationQuat>,
    pub(super) ell_colors: Vec<rerun::Color>,
    pub(super) mesh_positions: Vec<[f32; 3]>,
    pub(super) mesh_normals: Vec<[f32; 3]>,
    pub(super) mesh_colors: Vec<rerun::Color>,
}

/// Which shape archetypes an entity holds (to clear the ones a later message drops).
#[derive(Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct ShapeKinds {
    pub(super) boxes: bool,
    pub(super) cylinders: bool,
    pub(super) ellipsoids: bool,
    pub(super) mesh: bool,
}

pub(super) fn marker_color(c: &graspcue_log::msgs::ColorRGBA) -> rerun::Color {
    // An all-zero colour is the message default: draw it grey rather than invisible.
    if c.r == 0.0 && c.g == 0.0 && c.b == 0.0 && c.a == 0.0 {
        return rerun::Color::from_rgb(GREY.0, GREY.1, GREY.2);
    }
    rgba(c.r, c.g, c.b, c.a)
}

impl Shapes {
    /// Adds a marker given in the world, expressed in the entity frame `frame_from_world`.
    pub(super) fn add(
        &mut self,
        m: &Marker,
        frame_from_world: &Isometry3<f64>,
        skipped: &mut BTreeMap<String, usize>,
    ) {
        let pose = frame_from_world * m.pose.to_isometry();
        let s = Vector3::new(m.scale.x, m.scale.y, m.scale.z);
        let color = marker_color(&m.color);
        match m.r#type {
            Marker::CUBE => {
                self.box_centers.push(v3(&pose.translation.vector));
                self.box_half_sizes.push(v3(&(s * 0.5)));
                self.box_rotations.push(quat(&pose.rotation));
                self.box_colors.push(color);
            }
            Marker::SPHERE => {
                self.ell_centers.push(v3(&pose.translation.vector));
                self.ell_half_sizes.push(v3(&(s * 0.5)));
                self.ell_rotations.push(quat(&pose.rotation));
                self.ell_colors.push(color);
            }
            Marker::CYLINDER => {
                self.cyl_centers.push(v3(&pose.translation.vector));
                self.cyl_lengths.push(s.z as f32);
                self.cyl_radii.push((s.x.max(s.y) * 0.5) as f32);
                self.cyl_rotations.push(quat(&pose.rotation));
                self.cyl_colors.push(color);
            }
            Marker::TRIANGLE_LIST => {
                let per_vertex = m.colors.len() == m.points.len();
                for (k, tri) in m.points.chunks_exact(3).enumerate() {
                    let p: Vec<Vector3<f64>> = tri
                        .iter()
                        .map(|p| {
                            pose.transform_point(&nalgebra::Point3::new(
                                p.x * s.x,
                                p.y * s.y,
                                p.z * s.z,
                            ))
                            .coords
                        })
                        .collect();
                    let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
                    let n = if n.norm() > 1e-12 {
                        n.normalize()
                    } else {
                        Vector3::z()
                    };
                    for (j, p) in p.iter().enumerate() {
                        self.mesh_positions.push(v3(p));
                        self.mesh_normals.push(v3(&n));
                        self.mesh_colors.push(if per_vertex {
                            marker_color(&m.colors[3 * k + j])
                        } else {
                            color
                        });
                    }
                }
            }
            other => skip(skipped, format!("/scene/markers: marker type {other}")),
        }
    }

    pub(super) fn kinds(&self) -> ShapeKinds {
        ShapeKinds {
            boxes: !self.box_centers.is_empty(),
            cylinders: !self.cyl_centers.is_empty(),
            ellipsoids: !self.ell_centers.is_empty(),
            mesh: !self.mesh_positions.is_empty(),
        }
    }

    /// Logs the shapes at `t` (each kind present; `clear` the kinds that were there before).
    pub(super) fn log(
        self,
        em: &mut Emitter,
        path: &str,
        t: u64,
        before: ShapeKinds,
    ) -> Result<ShapeKinds, ReplayError> {
        use rerun::components::FillMode;
        let now = self.kinds();
        if now.boxes {
            em.row(
                path,
                Some(t),
                &rerun::Boxes3D::from_centers_and_half_sizes(self.box_centers, self.box_half_sizes)
                    .with_quaternions(self.box_rotations)
                    .with_colors(self.box_colors)
                    .with_fill_mode(FillMode::Solid),
            )?;
        } else if before.boxes {
            em.row(path, Some(t), &rerun::Boxes3D::clear_fields())?;
        }
        if now.cylinders {
            em.row(
                path,
                Some(t),
                &rerun::Cylinders3D::from_lengths_and_radii(self.cyl_lengths, self.cyl_radii)
                    .with_centers(self.cyl_centers)
                    .with_quaternions(self.cyl_rotations)
                    .with_colors(self.cyl_colors)
                    .with_fill_mode(FillMode::Solid),
            )?;
        } else if before.cylinders {
            em.row(path, Some(t), &rerun::Cylinders3D::clear_fields())?;
        }
        if now.ellipsoids {
            em.row(
                path,
                Some(t),
                &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                    self.ell_centers,
                    self.ell_half_sizes,
                )
                .with_quaternions(self.ell_rotations)
                .with_colors(self.ell_colors)
                .with_fill_mode(FillMode::Solid),
            )?;
        } else if before.ellipsoids {
            em.row(path, Some(t), &rerun::Ellipsoids3D::clear_fields())?;
        }
        if now.mesh {
            em.row(
                path,
                Some(t),
                &rerun::Mesh3D::new(self.mesh_positions)
                    .with_vertex_normals(self.mesh_normals)
                    .with_vertex_colors(self.mesh_colors),
            )?;
        } else if before.mesh {
            em.row(path, Some(t), &rerun::Mesh3D::clear_fields())?;
        }
        Ok(now)
    }
}

pub(super) fn is_world_frame(frame: &str) -> bool {
    matches!(frame, "" | graspcue_log::grasp_report::BASE_FRAME | "world")
}

/// An arrow along the approach axis (the grasp frame's z) ending at the grasp point.
pub(super) fn approach_arrow(
    world_from_grasp: &Isometry3<f64>,
    length_m: f64,
) -> ([f32; 3], [f32; 3]) {
    let iso = world_from_grasp;
    let z = iso.rotation * Vector3::z() * length_m;
    (v3(&(iso.translation.vector - z)), v3(&z))
}

pub(super) fn class_of(c: &GraspCandidate) -> u16 {
    match c.grasp_class {
        GraspCandidate::CLASS_DESIRED => 0,
        GraspCandidate::CLASS_UNDESIRED => 1,
        _ => 255,
    }
}
