//! The out-of-view test of a composed scene's targets: whether a ball can project onto any
//! pixel of a camera's image.

use pam_render::camera::Camera;
use scenes::glam::DVec3;

/// Whether any point of the ball (world, mm) can project onto a pixel centre of the image:
/// `false` when the ball lies wholly behind the camera or beyond one of the four planes
/// through the camera centre and the image's outer pixel edges.
pub fn may_be_seen(camera: &Camera, centre_mm: DVec3, radius_mm: f64) -> bool {
    let c = camera.world_to_camera.transform_point(centre_mm);
    let k = &camera.intrinsics;
    let (w, h) = (f64::from(k.width), f64::from(k.height));
    if c.z + radius_mm <= 0.0 {
        return false;
    }
    // A point in front of the camera projects to u >= -0.5 iff fx x + (cx + 0.5) z >= 0, and
    // so on for the other edges: the visible points lie on the inner side of every plane.
    let planes = [
        DVec3::new(k.fx, 0.0, k.cx + 0.5),
        DVec3::new(-k.fx, 0.0, w - 0.5 - k.cx),
        DVec3::new(0.0, k.fy, k.cy + 0.5),
        DVec3::new(0.0, -k.fy, h - 0.5 - k.cy),
    ];
    planes.iter().all(|n| n.dot(c) >= -radius_mm * n.length())
}
