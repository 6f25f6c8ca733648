//! Mode 5, Retrieve (paper 1, Table IV).

use super::runner::Runner;
use super::{GraspObserver, MissionState, Perception};
use crate::{MissionError, Mode};
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver};

/// Retrieve: lift back to the pre-grasp configuration `q_pre`, move to the deposit
/// configuration, open, wait, and return to the base configuration.
///
/// # Errors
/// The joint moves' errors ([`MissionError::Timeout`], platform failures).
pub(super) fn retrieve<P, V, F>(
    r: &mut Runner<'_, P, V, F>,
    st: &MissionState,
    q_pre: &[f64],
) -> Result<(), MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    let cfg = &st.cfg;
    let start = r.ctl.platform.now_s();
    r.move_to(Mode::Retrieve, q_pre)?;
    r.move_to(Mode::Retrieve, &cfg.deposit_q_rad)?;
    r.ctl.platform.set_pwm(-1.0)?;
    r.hold_still(Mode::Retrieve, 1.5)?;
    r.ctl.platform.set_pwm(0.0)?;
    r.move_to(Mode::Retrieve, &cfg.search.base_q_rad)?;
    r.span(Mode::Retrieve, start);
    Ok(())
}
