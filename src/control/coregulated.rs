//! The co-regulated controller (thesis Chapter 4, Algorithm 2): at every
//! control instant the cyber controller picks the next sampling rate, the
//! gain source supplies the DLQR gain for that period, and the feedback law
//! computes the input held for it.

use super::cyber::CyberController;
use super::gains::{
    DareEachStep, ForwardRiccati, GainSchedule, GainSource, GainSourceKind, RiccatiStart,
    SCHEDULE_POINTS,
};
use super::physical::{fmt_rate, FeedbackLaw};
use super::{ControlError, LqrCost};
use crate::guidance::Reference;
use crate::model::linear::augmented_model;
use crate::model::rotors::Actuation;
use crate::model::{CyberParams, Params, PhysState};
use crate::sim::{Command, ControlCounters, Controller};

/// Co-regulation: a rate-varying DLQR. Its lower rate limit is
/// [`CyberParams::effective_rate_min`]: never below the measured stable range.
pub struct CoRegulated {
    pub cyber: CyberController,
    pub law: FeedbackLaw,
    /// Rate reference used when the mission sets none, Hz.
    pub rate_ref: f64,
    gains: Box<dyn GainSource + Send>,
    kind: GainSourceKind,
    evaluations: u64,
}

impl CoRegulated {
    /// Build for a vehicle with co-regulation parameters `cyber`, a rate
    /// reference (Hz) and a gain source. The rate starts at the reference.
    pub fn new(
        params: &Params,
        cyber: &CyberParams,
        rate_ref: f64,
        kind: GainSourceKind,
    ) -> Result<Self, ControlError> {
        let (a, b) = augmented_model(&params.vehicle);
        let cost = LqrCost::from_weights(&params.lqr);
        let mut cyber = cyber.clone();
        cyber.rate_min = cyber.effective_rate_min().0;
        let cyber = &cyber;
        let initial = rate_ref.clamp(cyber.rate_min, cyber.rate_max);
        let gains: Box<dyn GainSource + Send> = match kind {
            GainSourceKind::Dare => Box::new(DareEachStep::new(&a, &b, &cost)),
            GainSourceKind::Fprb | GainSourceKind::FprbQ | GainSourceKind::FprbZero => {
                let start = kind.riccati_start().unwrap_or(RiccatiStart::Dare);
                Box::new(ForwardRiccati::starting_from(
                    &a,
                    &b,
                    &cost,
                    1.0 / initial,
                    start,
                )?)
            }
            GainSourceKind::Schedule => Box::new(GainSchedule::new(
                &a,
                &b,
                &cost,
                cyber.rate_min,
                cyber.rate_max,
                SCHEDULE_POINTS,
            )?),
        };
        Ok(CoRegulated {
            cyber: CyberController::new(cyber, initial),
            law: FeedbackLaw::for_vehicle(params),
            rate_ref,
            gains,
            kind,
            evaluations: 0,
        })
    }
}

impl Controller for CoRegulated {
    fn command(&mut self, _t: f64, x: &PhysState, r: &Reference) -> Command {
        self.evaluations += 1;
        let rate_ref = r.rate_ref.unwrap_or(self.rate_ref);
        let update = self.cyber.update(x, r, rate_ref);
        let period = 1.0 / update.rate;
        match self.gains.gain(period) {
            Ok(k) => Command {
                input: self.law.input(&k, x, r),
                period,
                rate_input: update.u_c,
                rate_ref,
            },
            // A period the gain source cannot serve: the engine reports the
            // non-finite input as lost control with the time.
            Err(_) => Command {
                input: crate::model::Input::repeat(f64::NAN),
                period,
                rate_input: update.u_c,
                rate_ref,
            },
        }
    }

    fn applied(&mut self, actuation: &Actuation, x: &PhysState, r: &Reference, period: f64) {
        self.law.integrate(actuation, x, r, period);
    }

    fn counters(&self) -> ControlCounters {
        self.gains.work().counters(self.evaluations)
    }

    fn label(&self) -> String {
        format!(
            "coreg@{}Hz/{}",
            fmt_rate(self.rate_ref),
            match self.kind {
                GainSourceKind::Dare => "dare",
                GainSourceKind::Fprb => "fprb",
                GainSourceKind::FprbQ => "fprb-q",
                GainSourceKind::FprbZero => "fprb-zero",
                GainSourceKind::Schedule => "schedule",
            }
        )
    }
}
