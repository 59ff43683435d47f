//! What the 3D view shows and how the viewer lays it out: the body-to-world
//! rotation, the static vehicle geometry, and the blueprint.

use crate::model::VehicleParams;
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
};

/// Quaternion `(x, y, z, w)` of the body-to-world rotation
/// `R = Rz(psi) Ry(theta) Rx(phi)` (ZYX Euler angles, thesis eq. 3.1 and
/// App. A; the same convention as `model::dynamics`).
pub fn body_to_world_quaternion(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (sr, cr) = (0.5 * phi).sin_cos();
    let (sp, cp) = (0.5 * theta).sin_cos();
    let (sy, cy) = (0.5 * psi).sin_cos();
    // q = qz(psi) * qy(theta) * qx(phi)
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// Rotor hub positions in the body frame (FLU, '+' layout of
/// `model::rotors`): 1 front (+x), 2 left (+y), 3 back (-x), 4 right (-y).
pub fn rotor_positions(p: &VehicleParams) -> [[f32; 3]; 4] {
    let l = p.arm_length as f32;
    [[l, 0.0, 0.0], [0.0, l, 0.0], [-l, 0.0, 0.0], [0.0, -l, 0.0]]
}

/// Colours of rotors 1..4: the front rotor is red so that the heading shows.
pub const ROTOR_COLORS: [[u8; 3]; 4] = [[230, 60, 50], [90, 90, 90], [90, 90, 90], [90, 90, 90]];

/// Static body geometry, logged once under `.../world/vehicle/body` (so it
/// moves with the vehicle's transform): two crossed arms and four rotor discs.
pub fn body_arms(p: &VehicleParams) -> rerun::LineStrips3D {
    let r = rotor_positions(p);
    rerun::LineStrips3D::new([[r[0], r[2]], [r[1], r[3]]])
        .with_colors([[40, 40, 40], [40, 40, 40]])
        .with_radii([(p.arm_length * 0.04).max(0.004) as f32])
}

/// The four rotor discs: thin cylinders along body z at the arm tips.
pub fn rotor_discs(p: &VehicleParams) -> rerun::Cylinders3D {
    let radius = p.rotor_radius as f32;
    rerun::Cylinders3D::from_lengths_and_radii([0.01_f32; 4], [radius; 4])
        .with_centers(rotor_positions(p))
        .with_colors(ROTOR_COLORS)
}

/// Entity prefix of one flight of a multi-flight recording:
/// `flights/<name>` with the name reduced to `[A-Za-z0-9_-]` (Rerun entity
/// path parts may not contain `/`, spaces are awkward in queries).
pub fn flight_prefix(name: &str) -> String {
    format!("flights/{}", slug(name))
}

/// A file- and entity-safe form of a label: lower case, runs of other
/// characters become `_` (e.g. `"DLQR @ 50 Hz"` -> `"dlqr_50_hz"`).
pub fn slug(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut gap = false;
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
            if gap && !out.is_empty() {
                out.push('_');
            }
            gap = false;
            out.push(if c == '.' {
                'p'
            } else {
                c.to_ascii_lowercase()
            });
        } else {
            gap = true;
        }
    }
    if out.is_empty() {
        out.push_str("flight");
    }
    out
}

/// Join an entity prefix ("" for a single flight) and a path.
pub fn join(prefix: &str, path: &str) -> String {
    if prefix.is_empty() {
        path.to_string()
    } else {
        format!("{prefix}/{path}")
    }
}

/// The planned LSPB trajectory as line strips, `(entity path, strips)` for
/// the blends (red) and the linear segments (blue) as in Figs. 5.2-5.5;
/// `pieces` are `(is_blend, points)`. A kind with no piece is left out.
pub(super) fn trajectory_strips(
    pieces: &[(bool, Vec<[f64; 3]>)],
) -> Vec<(&'static str, rerun::LineStrips3D)> {
    [
        (true, "world/mission/trajectory/blends", [220, 40, 40]),
        (false, "world/mission/trajectory/linear", [40, 90, 220]),
    ]
    .into_iter()
    .filter_map(|(blend, path, colour)| {
        let strips: Vec<Vec<[f32; 3]>> = pieces
            .iter()
            .filter(|(b, _)| *b == blend)
            .map(|(_, pts)| pts.iter().map(|p| p.map(|v| v as f32)).collect())
            .collect();
        (!strips.is_empty()).then(|| {
            let strips = rerun::LineStrips3D::new(strips)
                .with_colors([colour])
                .with_radii([0.01]);
            (path, strips)
        })
    })
    .collect()
}

/// A time-series view of `paths` (entity expressions) of every flight in
/// `prefixes` (`[""]`: one flight at the root).
pub(super) fn plot(title: &str, prefixes: &[String], paths: &[&str]) -> TimeSeriesView {
    TimeSeriesView::new(title).with_contents(
        prefixes
            .iter()
            .flat_map(|p| {
                paths
                    .iter()
                    .map(move |path| format!("+ /{}", join(p, path)))
            })
            .collect::<Vec<_>>(),
    )
}

/// The running metrics side by side, one plot each (their scales differ by
/// orders of magnitude): CSE (eq. 3.6), TE (eq. 4.4), CR (eq. 4.2).
pub(super) fn metrics_row(prefixes: &[String]) -> Horizontal {
    Horizontal::new(
        [
            ("CSE", "metrics/cse"),
            ("TE", "metrics/te"),
            ("CR", "metrics/cr"),
        ]
        .map(|(title, path)| plot(title, prefixes, &[path]).into()),
    )
}

/// The layout: the 3D view on the left; position, inputs and sampling-rate
/// plots on the right above the running metrics; events below the 3D view.
/// `prefixes` are the flights' entity prefixes (`[""]` for a single
/// flight); with several flights the 3D view overlays every flight and each
/// plot holds that quantity of every flight.
pub fn blueprint(prefixes: &[String]) -> Blueprint {
    let single = prefixes.len() == 1 && prefixes[0].is_empty();
    let origin_3d = if single {
        "/world".to_string()
    } else {
        "/flights".to_string()
    };
    let right = Vertical::new([
        plot("position", prefixes, &["state/position/**"]).into(),
        plot("inputs", prefixes, &["control/input/**"]).into(),
        plot(
            "sampling rate",
            prefixes,
            &["cyber/rate_hz", "cyber/rate_ref_hz"],
        )
        .into(),
        metrics_row(prefixes).into(),
    ])
    .with_row_shares([1.0, 1.0, 1.0, 0.7]);
    let events = TextLogView::new("events").with_contents(
        prefixes
            .iter()
            .map(|p| format!("+ /{}", join(p, "events")))
            .collect::<Vec<_>>(),
    );
    let left = Vertical::new([
        Spatial3DView::new("3D")
            .with_origin(origin_3d.as_str())
            .into(),
        events.into(),
    ])
    .with_row_shares([0.8, 0.2]);
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([0.55, 0.45]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    fn rx(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    }
    fn ry(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    }
    fn rz(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }

    /// The quaternion rotates vectors exactly as the explicit matrix product
    /// `Rz(psi) Ry(theta) Rx(phi)` does.
    #[test]
    fn quaternion_matches_zyx_matrix_product() {
        for &(phi, theta, psi) in &[
            (0.0, 0.0, 0.0),
            (0.3, 0.0, 0.0),
            (0.0, -0.4, 0.0),
            (0.0, 0.0, 2.5),
            (0.2, -0.7, 1.9),
            (-1.1, 0.5, -3.0),
        ] {
            let [x, y, z, w] = body_to_world_quaternion(phi, theta, psi);
            assert!(((x * x + y * y + z * z + w * w) - 1.0).abs() < 1e-12);
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let r = rz(psi) * ry(theta) * rx(phi);
            for v in [
                Vector3::x(),
                Vector3::y(),
                Vector3::z(),
                Vector3::new(0.3, -1.0, 2.0),
            ] {
                assert!(
                    (q * v - r * v).norm() < 1e-12,
                    "phi {phi} theta {theta} psi {psi}"
                );
            }
        }
    }

    #[test]
    fn slugs_are_entity_safe() {
        assert_eq!(slug("DLQR @ 50 Hz"), "dlqr_50_hz");
        assert_eq!(
            slug("Co-Reg @ 12.5 Hz (schedule)"),
            "co-reg_12p5_hz_schedule"
        );
        assert_eq!(slug("///"), "flight");
        assert_eq!(flight_prefix("a b"), "flights/a_b");
        assert_eq!(join("", "world"), "world");
        assert_eq!(join("flights/a", "world"), "flights/a/world");
    }
}
