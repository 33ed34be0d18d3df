//! The viewport's orbit camera: yaw and pitch about a target point, a distance, a field of
//! view. Pure math on `glam`, so it is tested without a window.

use eframe::egui::{Pos2, Rect, Vec2};
use glam::{Mat4, Vec3, Vec4Swizzles};

/// An orbit camera looking at `target` (Y up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    pub target: Vec3,
    /// Rotation about +Y; 0 looks from +Z (the character's front) towards −Z.
    pub yaw_rad: f32,
    /// Elevation above the ground plane.
    pub pitch_rad: f32,
    pub distance_m: f32,
    pub fov_y_rad: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Vec3::new(0.0, 0.9, 0.0),
            yaw_rad: 0.55,
            pitch_rad: 0.22,
            distance_m: 3.6,
            fov_y_rad: 40_f32.to_radians(),
        }
    }
}

const NEAR_M: f32 = 0.02;
const FAR_M: f32 = 500.0;

impl OrbitCamera {
    /// Where the camera sits.
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        self.target + self.distance_m * Vec3::new(sy * cp, sp, cy * cp)
    }

    #[must_use]
    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// Projection with depth in 0..1 (what wgpu wants).
    #[must_use]
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let proj = glam::camera::rh::proj::directx::perspective(
            self.fov_y_rad,
            aspect.max(1e-3),
            NEAR_M,
            FAR_M,
        );
        proj * self.view_from_world()
    }

    /// The camera's right and up directions in the world (for camera-facing quads).
    #[must_use]
    pub fn right_up(&self) -> (Vec3, Vec3) {
        let forward = (self.target - self.eye()).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward).normalize_or(Vec3::Y);
        (right, up)
    }

    /// Turns by a mouse drag (points).
    pub fn orbit(&mut self, drag: Vec2) {
        self.yaw_rad -= drag.x * 0.008;
        self.pitch_rad = (self.pitch_rad + drag.y * 0.008).clamp(-1.45, 1.45);
    }

    /// Slides the target in the view plane by a mouse drag (points) in a viewport of
    /// `height_pt` points, so that the point under the cursor stays under it.
    pub fn pan(&mut self, drag: Vec2, height_pt: f32) {
        let metres_per_pt =
            2.0 * self.distance_m * (self.fov_y_rad * 0.5).tan() / height_pt.max(1.0);
        let (right, up) = self.right_up();
        self.target += (-drag.x * right + drag.y * up) * metres_per_pt;
    }

    /// Moves closer (positive `scroll`) or further away.
    pub fn zoom(&mut self, scroll: f32) {
        self.distance_m = (self.distance_m * (-scroll * 0.002).exp()).clamp(0.2, 200.0);
    }

    /// Points at the middle of a box and backs off until it fits in view.
    pub fn frame_box(&mut self, min: Vec3, max: Vec3) {
        if !(min.is_finite() && max.is_finite()) || min.cmpgt(max).any() {
            return;
        }
        self.target = 0.5 * (min + max);
        let radius = (0.5 * (max - min).length()).max(0.25);
        self.distance_m = (radius / (self.fov_y_rad * 0.5).sin() * 1.05).clamp(0.2, 200.0);
    }

    /// Screen position of a world point in `rect`, or `None` behind the camera.
    #[must_use]
    pub fn project(&self, rect: Rect, pos_in_world: Vec3) -> Option<Pos2> {
        let clip = self.clip_from_world(rect.aspect_ratio()) * pos_in_world.extend(1.0);
        if clip.w <= NEAR_M * 0.5 {
            return None;
        }
        let ndc = clip.xy() / clip.w;
        Some(Pos2::new(
            rect.left() + (ndc.x * 0.5 + 0.5) * rect.width(),
            rect.top() + (0.5 - ndc.y * 0.5) * rect.height(),
        ))
    }
}

/// The index of the point nearest to `pointer` among `screen_pos`, within `radius_pt`.
#[must_use]
pub fn pick_nearest(screen_pos: &[Option<Pos2>], pointer: Pos2, radius_pt: f32) -> Option<usize> {
    screen_pos
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.map(|p| (i, p.distance(pointer))))
        .filter(|(_, d)| *d <= radius_pt)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_the_centre_and_up_is_up() {
        let cam = OrbitCamera::default();
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        let c = cam.project(rect, cam.target).expect("target is in front");
        assert!((c - rect.center()).length() < 1e-3, "{c:?}");
        let above = cam
            .project(rect, cam.target + Vec3::Y * 0.5)
            .expect("in front");
        assert!(above.y < c.y, "higher in the world is higher on screen");
    }

    #[test]
    fn behind_the_camera_does_not_project() {
        let cam = OrbitCamera::default();
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        let behind = cam.eye() + (cam.eye() - cam.target);
        assert!(cam.project(rect, behind).is_none());
    }

    #[test]
    fn framing_fits_the_box() {
        let mut cam = OrbitCamera::default();
        cam.frame_box(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
        assert_eq!(cam.target, Vec3::new(0.0, 1.0, 0.0));
        assert!(cam.distance_m > 1.7);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(600.0, 600.0));
        let top = cam
            .project(rect, Vec3::new(0.0, 2.0, 0.0))
            .expect("in front");
        assert!(rect.contains(top), "{top:?}");
    }

    #[test]
    fn picking_takes_the_nearest_within_reach() {
        let pts = [Some(Pos2::new(0.0, 0.0)), None, Some(Pos2::new(10.0, 0.0))];
        assert_eq!(pick_nearest(&pts, Pos2::new(8.0, 1.0), 5.0), Some(2));
        assert_eq!(pick_nearest(&pts, Pos2::new(50.0, 1.0), 5.0), None);
    }
}
