//! Cameras that frame a bounding sphere, evenly spaced around the vertical (+Y) axis.

use glam::{Mat4, Vec3, Vec4};

/// Vertical field of view. Narrow enough that perspective barely distorts, wide enough that the
/// camera stays close to the object (depth precision).
pub const FOV_Y_DEG: f32 = 30.0;

/// One view: where it stands and the matrices the shader needs.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: Vec3,
    pub view: Mat4,
    pub proj: Mat4,
}

impl Camera {
    pub fn view_proj(&self) -> Mat4 {
        self.proj * self.view
    }

    /// Pixel coordinates (x right, y down, in [0, size)) of a world point in a square image of
    /// `size` pixels, and its depth in [0, 1].
    pub fn project(&self, p: Vec3, size: u32) -> (f32, f32, f32) {
        let c = self.view_proj() * Vec4::new(p.x, p.y, p.z, 1.0);
        let ndc = c.truncate() / c.w;
        let s = size as f32;
        ((ndc.x * 0.5 + 0.5) * s, (0.5 - ndc.y * 0.5) * s, ndc.z)
    }

    /// Unit direction toward the light, a headlight from above-left of the camera so that
    /// shapes read in every view the same way.
    pub fn light_dir(&self) -> Vec3 {
        let inv = self.view.inverse();
        inv.transform_vector3(Vec3::new(-0.35, 0.5, 1.0).normalize()).normalize()
    }
}

/// `count` views of the sphere (`center`, `radius`) at `elevation_deg` above the horizon, the
/// first looking from +Z toward −Z (the glTF front), the others stepping by 360°/count
/// counter-clockwise seen from above. The sphere fits the (square) frame exactly, with a 4 %
/// margin.
pub fn orbit(center: Vec3, radius: f32, count: u32, elevation_deg: f32) -> Vec<Camera> {
    let half = (FOV_Y_DEG.to_radians()) * 0.5;
    let dist = radius * 1.04 / half.sin();
    let near = (dist - radius * 1.01).max(dist * 1e-3);
    let far = dist + radius * 1.01;
    let proj = Mat4::perspective_rh(2.0 * half, 1.0, near, far);
    let el = elevation_deg.to_radians();
    (0..count)
        .map(|i| {
            let az = std::f32::consts::TAU * i as f32 / count as f32;
            let dir = Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
            let eye = center + dir * dist;
            // Looking straight down or up, +Y cannot be "up": take the azimuth's backward
            // direction instead, so the image still turns with the view index.
            let up = if el.cos() < 1e-3 { Vec3::new(-az.sin(), 0.0, -az.cos()) * el.sin().signum() } else { Vec3::Y };
            Camera { eye, view: Mat4::look_at_rh(eye, center, up), proj }
        })
        .collect()
}
