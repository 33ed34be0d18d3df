//! The viewport's orbit camera: yaw and pitch about a target point, a distance, a field of
//! view, perspective or orthographic. Pure math on `glam`, so it is tested without a window.

use eframe::egui::{Pos2, Rect, Vec2};
use glam::{Mat4, Vec3, Vec4Swizzles};

/// How the camera projects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    Perspective,
    /// Parallel rays; the view is as tall as a perspective view's at the target.
    Orthographic,
}

/// The standard views: front, side and top are orthographic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewPreset {
    Perspective,
    /// From +Z, the character's front.
    Front,
    /// From +X, the character's left side.
    Side,
    /// From above.
    Top,
}

impl ViewPreset {
    pub const ALL: [Self; 4] = [Self::Perspective, Self::Front, Self::Side, Self::Top];

    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Perspective => "Perspective",
            Self::Front => "Front",
            Self::Side => "Side",
            Self::Top => "Top",
        }
    }
}

/// Just short of straight down: the view's up stays defined.
const TOP_PITCH_RAD: f32 = std::f32::consts::FRAC_PI_2 - 1e-4;
/// How far back an orthographic camera's eye sits for shading and camera-facing quads (it sees
/// along parallel rays, so the distance changes nothing else).
const ORTHO_EYE_M: f32 = 60.0;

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
    pub projection: Projection,
    /// The standard view this is, until the user orbits away from it.
    pub preset: ViewPreset,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Vec3::new(0.0, 0.9, 0.0),
            yaw_rad: 0.55,
            pitch_rad: 0.22,
            distance_m: 3.6,
            fov_y_rad: 40_f32.to_radians(),
            projection: Projection::Perspective,
            preset: ViewPreset::Perspective,
        }
    }
}

const NEAR_M: f32 = 0.02;
const FAR_M: f32 = 500.0;

impl OrbitCamera {
    /// Unit vector from the target towards the camera.
    #[must_use]
    pub fn back(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        Vec3::new(sy * cp, sp, cy * cp)
    }

    /// Where the camera sits (an orthographic camera: far back along its view).
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        let distance = match self.projection {
            Projection::Perspective => self.distance_m,
            Projection::Orthographic => self.distance_m.max(ORTHO_EYE_M),
        };
        self.target + distance * self.back()
    }

    #[must_use]
    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// Half the height of the view at the target, metres.
    #[must_use]
    pub fn half_height_m(&self) -> f32 {
        self.distance_m * (self.fov_y_rad * 0.5).tan()
    }

    /// Projection with depth in 0..1 (what wgpu wants).
    #[must_use]
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let aspect = aspect.max(1e-3);
        let proj = match self.projection {
            Projection::Perspective => {
                glam::camera::rh::proj::directx::perspective(self.fov_y_rad, aspect, NEAR_M, FAR_M)
            }
            Projection::Orthographic => {
                let h = self.half_height_m();
                let w = h * aspect;
                glam::camera::rh::proj::directx::orthographic(-w, w, -h, h, NEAR_M, FAR_M)
            }
        };
        proj * self.view_from_world()
    }

    /// Switches to a standard view, keeping the target and the zoom.
    pub fn set_preset(&mut self, preset: ViewPreset) {
        self.preset = preset;
        match preset {
            ViewPreset::Perspective => self.projection = Projection::Perspective,
            ViewPreset::Front => self.look_along(0.0, 0.0),
            ViewPreset::Side => self.look_along(std::f32::consts::FRAC_PI_2, 0.0),
            ViewPreset::Top => self.look_along(0.0, TOP_PITCH_RAD),
        }
    }

    fn look_along(&mut self, yaw_rad: f32, pitch_rad: f32) {
        self.yaw_rad = yaw_rad;
        self.pitch_rad = pitch_rad;
        self.projection = Projection::Orthographic;
    }

    /// Metres per point at `pos` in a viewport `height_pt` points tall (for sizes that stay
    /// constant on screen).
    #[must_use]
    pub fn metres_per_point(&self, pos: Vec3, height_pt: f32) -> f32 {
        let half = match self.projection {
            Projection::Perspective => {
                let depth = (pos - self.eye()).dot(-self.back()).max(NEAR_M);
                depth * (self.fov_y_rad * 0.5).tan()
            }
            Projection::Orthographic => self.half_height_m(),
        };
        2.0 * half / height_pt.max(1.0)
    }

    /// The ray under a screen point of `rect`: origin and unit direction.
    #[must_use]
    pub fn ray(&self, rect: Rect, pointer: Pos2) -> (Vec3, Vec3) {
        let ndc_x = (pointer.x - rect.left()) / rect.width().max(1.0) * 2.0 - 1.0;
        let ndc_y = 1.0 - (pointer.y - rect.top()) / rect.height().max(1.0) * 2.0;
        let world_from_clip = self.clip_from_world(rect.aspect_ratio()).inverse();
        let near = world_from_clip.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = world_from_clip.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        (near, (far - near).normalize_or(-self.back()))
    }

    /// Where the ray under `pointer` meets the plane through `point` with normal `normal`;
    /// `None` when the ray runs along the plane or away from it.
    #[must_use]
    pub fn pointer_on_plane(
        &self,
        rect: Rect,
        pointer: Pos2,
        point: Vec3,
        normal: Vec3,
    ) -> Option<Vec3> {
        let (origin, dir) = self.ray(rect, pointer);
        let denom = dir.dot(normal);
        if denom.abs() < 1e-4 {
            return None;
        }
        let t = (point - origin).dot(normal) / denom;
        (t.is_finite() && t >= 0.0).then(|| origin + dir * t)
    }

    /// The camera's right and up directions in the world (for camera-facing quads).
    #[must_use]
    pub fn right_up(&self) -> (Vec3, Vec3) {
        let forward = (self.target - self.eye()).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward).normalize_or(Vec3::Y);
        (right, up)
    }

    /// Turns by a mouse drag (points). Orbiting away from front, side or top goes back to
    /// perspective, as most 3D editors do.
    pub fn orbit(&mut self, drag: Vec2) {
        if drag == Vec2::ZERO {
            return;
        }
        self.yaw_rad -= drag.x * 0.008;
        self.pitch_rad = (self.pitch_rad + drag.y * 0.008).clamp(-1.45, 1.45);
        self.set_preset(ViewPreset::Perspective);
    }

    /// Slides the target in the view plane by a mouse drag (points) in a viewport of
    /// `height_pt` points, so that the point under the cursor stays under it.
    pub fn pan(&mut self, drag: Vec2, height_pt: f32) {
        let metres_per_pt = 2.0 * self.half_height_m() / height_pt.max(1.0);
        let (right, up) = self.right_up();
        self.target += (-drag.x * right + drag.y * up) * metres_per_pt;
    }

    /// Moves closer (positive `scroll`) or further away.
    pub fn zoom(&mut self, scroll: f32) {
        self.distance_m = (self.distance_m * (-scroll * 0.002).exp()).clamp(0.2, 200.0);
    }

    /// Zooms toward the point under `pointer` (in the plane through the target facing the
    /// camera): that point stays under the pointer.
    pub fn zoom_at(&mut self, scroll: f32, rect: Rect, pointer: Pos2) {
        let Some(anchor) = self.pointer_on_plane(rect, pointer, self.target, self.back()) else {
            self.zoom(scroll);
            return;
        };
        let before = self.distance_m;
        self.zoom(scroll);
        let k = self.distance_m / before;
        self.target = anchor + (self.target - anchor) * k;
    }

    /// Moves the target by `delta` (following the character), the view unchanged.
    pub fn follow(&mut self, delta: Vec3) {
        if delta.is_finite() {
            self.target += delta;
        }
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
    fn presets_look_along_the_axes_orthographically() {
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        let mut cam = OrbitCamera::default();
        cam.set_preset(ViewPreset::Side);
        assert_eq!(cam.projection, Projection::Orthographic);
        assert!(cam.back().abs_diff_eq(Vec3::X, 1e-5));
        // Parallel rays: moving a point along the view does not move it on screen.
        let a = cam.project(rect, cam.target + Vec3::Y * 0.5).unwrap();
        let b = cam
            .project(rect, cam.target + Vec3::Y * 0.5 - Vec3::X * 3.0)
            .unwrap();
        assert!(a.distance(b) < 1e-3, "{a:?} {b:?}");
        cam.set_preset(ViewPreset::Top);
        let up = cam.project(rect, cam.target + Vec3::Y).unwrap();
        assert!(up.distance(rect.center()) < 0.5, "top view looks down Y");
        cam.orbit(Vec2::new(10.0, 0.0));
        assert_eq!(cam.projection, Projection::Perspective);
        assert_eq!(cam.preset, ViewPreset::Perspective);
    }

    #[test]
    fn rays_come_back_to_the_projected_point() {
        let rect = Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(800.0, 600.0));
        for preset in ViewPreset::ALL {
            let mut cam = OrbitCamera::default();
            cam.set_preset(preset);
            let p = Vec3::new(0.3, 0.4, -0.2);
            let s = cam.project(rect, p).unwrap();
            let hit = cam
                .pointer_on_plane(rect, s, p, cam.back())
                .expect("the ray meets the plane");
            assert!(hit.distance(p) < 1e-3, "{preset:?}: {hit} vs {p}");
        }
    }

    #[test]
    fn zooming_keeps_the_point_under_the_cursor() {
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        for preset in [ViewPreset::Perspective, ViewPreset::Front] {
            let mut cam = OrbitCamera::default();
            cam.set_preset(preset);
            let pointer = Pos2::new(620.0, 150.0);
            let under = cam
                .pointer_on_plane(rect, pointer, cam.target, cam.back())
                .unwrap();
            cam.zoom_at(300.0, rect, pointer);
            let after = cam.project(rect, under).unwrap();
            assert!(after.distance(pointer) < 0.5, "{preset:?}: {after:?}");
        }
    }

    #[test]
    fn sizes_per_point_match_the_projection() {
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0));
        for preset in [ViewPreset::Perspective, ViewPreset::Side] {
            let mut cam = OrbitCamera::default();
            cam.set_preset(preset);
            let p = cam.target + Vec3::new(0.1, 0.2, 0.0);
            let m = cam.metres_per_point(p, rect.height());
            let (right, _) = cam.right_up();
            let a = cam.project(rect, p).unwrap();
            let b = cam.project(rect, p + right * m * 50.0).unwrap();
            assert!(
                (a.distance(b) - 50.0).abs() < 1.0,
                "{preset:?}: {}",
                a.distance(b)
            );
        }
    }

    #[test]
    fn picking_takes_the_nearest_within_reach() {
        let pts = [Some(Pos2::new(0.0, 0.0)), None, Some(Pos2::new(10.0, 0.0))];
        assert_eq!(pick_nearest(&pts, Pos2::new(8.0, 1.0), 5.0), Some(2));
        assert_eq!(pick_nearest(&pts, Pos2::new(50.0, 1.0), 5.0), None);
    }
}
