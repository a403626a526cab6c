//! The exchangeability gate of `cpnav-exchangeability` as a [`ScoreGate`] (paper Sec. 3.2.1):
//! a warm-up batch of `W0` new scores is tested once against the calibration scores of the
//! gate horizon with the block-permutation KS test; `p < alpha_gate` switches to ACP.

use crate::error::{Result, SamplingError};
use crate::uncertainty::{GateStatus, ScoreGate};
use cpnav_exchangeability::{ExchangeabilityGate, GateConfig, GateDecision};

impl ScoreGate for ExchangeabilityGate {
    fn push(&mut self, score: f64) -> Result<GateStatus> {
        let decision = ExchangeabilityGate::push(self, score)
            .map_err(|e| SamplingError::Gate(e.to_string()))?;
        Ok(status_of(decision))
    }
}

/// Our view of a [`GateDecision`].
pub fn status_of(decision: &GateDecision) -> GateStatus {
    match decision {
        GateDecision::Undecided { collected, needed } => GateStatus::Undecided {
            collected: *collected,
            needed: *needed,
        },
        GateDecision::Exchangeable(o) => GateStatus::Exchangeable {
            ks: o.ks,
            p_value: o.p_value,
        },
        GateDecision::NotExchangeable(o) => GateStatus::NotExchangeable {
            ks: o.ks,
            p_value: o.p_value,
        },
    }
}

/// Builds the gate on a calibration column.
///
/// # Errors
/// [`SamplingError::Gate`] for a bad configuration or bad calibration scores.
pub fn exchangeability_gate(
    calibration: Vec<f64>,
    config: GateConfig,
) -> Result<Box<dyn ScoreGate>> {
    let gate = ExchangeabilityGate::new(calibration, config)
        .map_err(|e| SamplingError::Gate(e.to_string()))?;
    Ok(Box::new(gate))
}
