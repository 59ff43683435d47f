//! Where the physical controller gets its gain for a new sampling period
//! (thesis 4.1, Algorithm 2). Three interchangeable
//! sources behind one trait:
//!
//! - [`DareEachStep`]: discretise and solve the DARE at every step (what the
//!   thesis did with `c2d` + `dlqr`);
//! - [`ForwardRiccati`]: one forward Riccati recursion step per control step
//!   with the current `Phi`, `Gamma` (the FPRB controller), `P` starting from
//!   the DARE solution at the initial rate;
//! - [`GainSchedule`]: gains precomputed on a log-spaced grid of rates at
//!   start-up, linearly interpolated in `log(rate)`.

use super::discretize::zoh;
use super::riccati::{riccati_step, solve_dare};
use super::{ControlError, Gain, LqrCost};
use crate::model::linear::{AugA, AugB};
use serde::{Deserialize, Serialize};

/// Which gain source a co-regulated controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GainSourceKind {
    Dare,
    /// Forward Riccati with `P_0` the DARE solution at the initial rate.
    Fprb,
    /// Forward Riccati with `P_0 = Q` (one step of the recursion from a
    /// cold start: smaller gains at first).
    #[serde(rename = "fprb-q")]
    FprbQ,
    /// Forward Riccati with `P_0 = 0` (a cold start: the first gain is 0).
    #[serde(rename = "fprb-zero")]
    FprbZero,
    Schedule,
}

/// The initial Riccati matrix `P_0` of a [`ForwardRiccati`] recursion. The
/// thesis starts the FPRB from the DARE solution (4.1); `Q` and `0` are the
/// cold starts its under-damped first inputs could come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RiccatiStart {
    Dare,
    Q,
    Zero,
}

impl GainSourceKind {
    /// The forward-Riccati start of an FPRB source, `None` for the others.
    pub fn riccati_start(self) -> Option<RiccatiStart> {
        match self {
            GainSourceKind::Fprb => Some(RiccatiStart::Dare),
            GainSourceKind::FprbQ => Some(RiccatiStart::Q),
            GainSourceKind::FprbZero => Some(RiccatiStart::Zero),
            GainSourceKind::Dare | GainSourceKind::Schedule => None,
        }
    }
}

/// Counted work of a gain source.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct GainWork {
    pub dare_solves: u64,
    pub riccati_steps: u64,
    pub schedule_lookups: u64,
    pub discretisations: u64,
}

impl GainWork {
    /// A controller's work counters: `evaluations` control-law runs and this
    /// gain work.
    pub fn counters(&self, evaluations: u64) -> crate::sim::ControlCounters {
        crate::sim::ControlCounters {
            evaluations,
            dare_solves: self.dare_solves,
            riccati_steps: self.riccati_steps,
            schedule_lookups: self.schedule_lookups,
            discretisations: self.discretisations,
        }
    }
}

/// A gain for any sampling period in the supported range.
pub trait GainSource {
    /// The state-feedback gain to use for a hold of `period` seconds.
    fn gain(&mut self, period: f64) -> Result<Gain, ControlError>;
    /// Work done so far (start-up work included).
    fn work(&self) -> GainWork;
}

/// Solve the DARE at every control step.
#[derive(Debug, Clone)]
pub struct DareEachStep {
    a: AugA,
    b: AugB,
    cost: LqrCost,
    work: GainWork,
}

impl DareEachStep {
    pub fn new(a: &AugA, b: &AugB, cost: &LqrCost) -> Self {
        DareEachStep {
            a: *a,
            b: *b,
            cost: cost.clone(),
            work: GainWork::default(),
        }
    }
}

impl GainSource for DareEachStep {
    fn gain(&mut self, period: f64) -> Result<Gain, ControlError> {
        let model = zoh(&self.a, &self.b, period)?;
        self.work.discretisations += 1;
        let sol = solve_dare(&model, &self.cost)?;
        self.work.dare_solves += 1;
        Ok(sol.k)
    }
    fn work(&self) -> GainWork {
        self.work
    }
}

/// One forward Riccati step per control step (FPRB, thesis 4.1).
#[derive(Debug, Clone)]
pub struct ForwardRiccati {
    a: AugA,
    b: AugB,
    cost: LqrCost,
    p: AugA,
    work: GainWork,
}

impl ForwardRiccati {
    /// `P` starts from the DARE solution at `initial_period`.
    pub fn new(
        a: &AugA,
        b: &AugB,
        cost: &LqrCost,
        initial_period: f64,
    ) -> Result<Self, ControlError> {
        Self::starting_from(a, b, cost, initial_period, RiccatiStart::Dare)
    }

    /// `P_0` as `start` says (the DARE solution at `initial_period`, `Q`, or 0).
    pub fn starting_from(
        a: &AugA,
        b: &AugB,
        cost: &LqrCost,
        initial_period: f64,
        start: RiccatiStart,
    ) -> Result<Self, ControlError> {
        let mut work = GainWork::default();
        let p = match start {
            RiccatiStart::Dare => {
                let model = zoh(a, b, initial_period)?;
                work.discretisations += 1;
                work.dare_solves += 1;
                solve_dare(&model, cost)?.p
            }
            RiccatiStart::Q => cost.q,
            RiccatiStart::Zero => AugA::zeros(),
        };
        Ok(ForwardRiccati {
            a: *a,
            b: *b,
            cost: cost.clone(),
            p,
            work,
        })
    }

    /// The current Riccati matrix.
    pub fn p(&self) -> &AugA {
        &self.p
    }
}

impl GainSource for ForwardRiccati {
    fn gain(&mut self, period: f64) -> Result<Gain, ControlError> {
        let model = zoh(&self.a, &self.b, period)?;
        self.work.discretisations += 1;
        let (p_next, k) = riccati_step(&model, &self.cost, &self.p);
        self.work.riccati_steps += 1;
        if !p_next.iter().all(|v| v.is_finite()) || !k.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NoStabilisingSolution {
                period,
                reason: "forward Riccati step produced a non-finite matrix".into(),
            });
        }
        self.p = p_next;
        Ok(k)
    }
    fn work(&self) -> GainWork {
        self.work
    }
}

/// Gains precomputed on a log-spaced rate grid, interpolated in `log(rate)`.
#[derive(Debug, Clone)]
pub struct GainSchedule {
    log_rates: Vec<f64>,
    gains: Vec<Gain>,
    work: GainWork,
}

/// Default number of grid points of a [`GainSchedule`].
pub const SCHEDULE_POINTS: usize = 241;

impl GainSchedule {
    /// Precompute `points` gains between `rate_min` and `rate_max` Hz.
    pub fn new(
        a: &AugA,
        b: &AugB,
        cost: &LqrCost,
        rate_min: f64,
        rate_max: f64,
        points: usize,
    ) -> Result<Self, ControlError> {
        let points = points.max(2);
        let (l0, l1) = (rate_min.ln(), rate_max.ln());
        let mut log_rates = Vec::with_capacity(points);
        let mut gains = Vec::with_capacity(points);
        for i in 0..points {
            let lr = l0 + (l1 - l0) * i as f64 / (points - 1) as f64;
            let model = zoh(a, b, 1.0 / lr.exp())?;
            gains.push(solve_dare(&model, cost)?.k);
            log_rates.push(lr);
        }
        Ok(GainSchedule {
            log_rates,
            gains,
            work: GainWork {
                dare_solves: points as u64,
                discretisations: points as u64,
                ..Default::default()
            },
        })
    }

    /// The interpolated gain at `rate` Hz (clamped to the grid).
    pub fn lookup(&self, rate: f64) -> Gain {
        let lr = rate.ln();
        let n = self.log_rates.len();
        if !lr.is_finite() || lr <= self.log_rates[0] {
            return self.gains[0];
        }
        if lr >= self.log_rates[n - 1] {
            return self.gains[n - 1];
        }
        let step = self.log_rates[1] - self.log_rates[0];
        let i = (((lr - self.log_rates[0]) / step) as usize).min(n - 2);
        let w = (lr - self.log_rates[i]) / (self.log_rates[i + 1] - self.log_rates[i]);
        self.gains[i] * (1.0 - w) + self.gains[i + 1] * w
    }
}

impl GainSource for GainSchedule {
    fn gain(&mut self, period: f64) -> Result<Gain, ControlError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(ControlError::PeriodOutOfRange { period });
        }
        self.work.schedule_lookups += 1;
        Ok(self.lookup(1.0 / period))
    }
    fn work(&self) -> GainWork {
        self.work
    }
}
