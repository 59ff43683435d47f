//! What a flight's recording plots: the entities of a snapshot's row
//! ([`PLOT_ENTITIES`], [`N_SCALARS`] values in all), their series names
//! and colours, and the precomputed entity paths of one flight ([`Paths`]).

use super::scene::join;
use rerun::EntityPath;

/// Precomputed entity paths of one flight (building an `EntityPath` parses
/// the string; these are cloned, which is cheap).
pub(super) struct Paths {
    pub(super) vehicle: EntityPath,
    pub(super) reference: EntityPath,
    pub(super) trail: EntityPath,
    pub(super) path_prefix: String,
    pub(super) events: EntityPath,
    /// The plotted series: each entity holds a slice of a snapshot's row.
    pub(super) plots: Vec<(EntityPath, std::ops::Range<usize>)>,
    pub(super) thrust_limits: EntityPath,
    pub(super) input_limits: EntityPath,
}

/// One plotted entity: path, and the names and colours of its series (one
/// instance each, taken from consecutive values of a snapshot's row). Related
/// series share an entity, so a row of plots costs one time and one row-id
/// column per entity rather than per value.
pub(super) struct PlotEntity {
    pub(super) path: &'static str,
    pub(super) names: &'static [&'static str],
    pub(super) colors: &'static [[u8; 3]],
}

const RGB: [u8; 3] = [220, 50, 50];
const GREEN: [u8; 3] = [40, 160, 40];
const BLUE: [u8; 3] = [40, 80, 220];
const AMBER: [u8; 3] = [200, 140, 0];
pub(super) const GREY: [u8; 3] = [150, 150, 150];
const XYZ_AND_REF: [[u8; 3]; 6] = [
    RGB,
    GREEN,
    BLUE,
    [240, 150, 150],
    [140, 210, 140],
    [140, 170, 240],
];

/// The plotted entities, in the order of a snapshot's row (see
/// the logging thread's `Writer::snapshot`): [`N_SCALARS`] values in all.
pub(super) const PLOT_ENTITIES: [PlotEntity; 14] = [
    PlotEntity {
        path: "state/position",
        names: &["x", "y", "z", "x_ref", "y_ref", "z_ref"],
        colors: &XYZ_AND_REF,
    },
    PlotEntity {
        path: "state/velocity",
        names: &["vx", "vy", "vz", "vx_ref", "vy_ref", "vz_ref"],
        colors: &XYZ_AND_REF,
    },
    PlotEntity {
        path: "state/attitude",
        names: &["phi", "theta", "psi", "phi_ref", "theta_ref", "psi_ref"],
        colors: &XYZ_AND_REF,
    },
    PlotEntity {
        path: "control/input",
        names: &INPUT_NAMES,
        colors: &[RGB, GREEN, BLUE, AMBER],
    },
    PlotEntity {
        path: "control/thrust",
        names: &["T1", "T2", "T3", "T4"],
        colors: &[RGB, GREEN, BLUE, AMBER],
    },
    PlotEntity {
        path: "cyber/rate_hz",
        names: &["x_c"],
        colors: &[BLUE],
    },
    PlotEntity {
        path: "cyber/rate_ref_hz",
        names: &["x_c,ref"],
        colors: &[GREY],
    },
    PlotEntity {
        path: "cyber/u_c",
        names: &["u_c"],
        colors: &[BLUE],
    },
    PlotEntity {
        path: "cyber/exec_time_us",
        names: &["exec time (us)"],
        colors: &[AMBER],
    },
    PlotEntity {
        path: "cyber/utilization",
        names: &["utilisation"],
        colors: &[AMBER],
    },
    PlotEntity {
        path: "power/total_w",
        names: &["power (W)"],
        colors: &[RGB],
    },
    PlotEntity {
        path: "metrics/cse",
        names: &["CSE"],
        colors: &[RGB],
    },
    PlotEntity {
        path: "metrics/te",
        names: &["TE"],
        colors: &[GREEN],
    },
    PlotEntity {
        path: "metrics/cr",
        names: &["CR"],
        colors: &[BLUE],
    },
];

pub(super) const INPUT_NAMES: [&str; 4] = ["tau_phi", "tau_theta", "tau_psi", "thrust_dev"];

impl Paths {
    pub(super) fn new(prefix: &str) -> Self {
        let e = |p: &str| EntityPath::from(join(prefix, p));
        let mut start = 0;
        let plots = PLOT_ENTITIES
            .iter()
            .map(|p| {
                let range = start..start + p.names.len();
                start = range.end;
                (e(p.path), range)
            })
            .collect();
        Paths {
            vehicle: e("world/vehicle"),
            reference: e("world/reference"),
            trail: e("world/trail"),
            path_prefix: join(prefix, "world/path"),
            events: e("events"),
            plots,
            thrust_limits: e("control/thrust/limits"),
            input_limits: e("control/input/limits"),
        }
    }
}

/// Scalar series per plot snapshot, in the order of [`PLOT_ENTITIES`].
pub(super) const N_SCALARS: usize = 35;
const _: () = {
    let (mut i, mut n) = (0, 0);
    while i < PLOT_ENTITIES.len() {
        assert!(PLOT_ENTITIES[i].names.len() == PLOT_ENTITIES[i].colors.len());
        n += PLOT_ENTITIES[i].names.len();
        i += 1;
    }
    assert!(n == N_SCALARS, "PLOT_ENTITIES must cover a snapshot's row");
};
