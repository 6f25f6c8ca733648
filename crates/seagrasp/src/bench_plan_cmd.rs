//! `seagrasp bench plan`: RRT-Connect on the §5.2 tank (8-DoF gantry + arm, map surveyed by the
//! simulated depth sensor), optionally side by side with OMPL RRTConnect + FCL on the same
//! problems (bench/ompl/run.sh builds the peer and runs this). The harness (and the peer's
//! problem format) is [`seagrasp_experiments::bench::plan_bench`]; this module reports.

use crate::args::bench::PlanBenchArgs;
use crate::output::{emit, Report};
use anyhow::{bail, Result};
use seagrasp_experiments::bench::{
    plan_bench, PlanBenchConfig, PlanBenchProblem, PlanSide, ValidityAgreement,
};
use serde::Serialize;
use std::fmt::Write;

/// One problem as the JSON prints it.
#[derive(Debug, Serialize)]
struct ProblemJson {
    problem: &'static str,
    description: &'static str,
    seagrasp: PlanSide,
    ompl_fcl: Option<PlanSide>,
    plan_time_ratio_ompl_over_seagrasp: Option<f64>,
    validity_agreement_with_fcl: Option<ValidityAgreement>,
}

/// `bench plan`: both problems on both sides.
#[derive(Debug, Serialize)]
pub struct PlanBenchReport {
    seeds: u64,
    problems: Vec<ProblemJson>,
}

impl From<&PlanBenchProblem> for ProblemJson {
    fn from(p: &PlanBenchProblem) -> Self {
        Self {
            problem: p.name,
            description: p.description,
            seagrasp: p.seagrasp,
            ompl_fcl: p.ompl_fcl,
            plan_time_ratio_ompl_over_seagrasp: p
                .ompl_fcl
                .map(|t| t.plan_ms_median / p.seagrasp.plan_ms_median),
            validity_agreement_with_fcl: p.agreement,
        }
    }
}

impl Report for PlanBenchReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        for p in &self.problems {
            let mine = p.seagrasp;
            write!(
                out,
                "{}\n  seagrasp: {}/{} solved, median {:.2} ms, median path length {:.3}",
                p.description,
                mine.success,
                mine.runs,
                mine.plan_ms_median,
                mine.path_length_median
            )?;
            if let Some(t) = p.ompl_fcl {
                write!(
                    out,
                    "\n  OMPL+FCL: {}/{} solved, median {:.2} ms, median path length {:.3}\n  OMPL+FCL / seagrasp plan time: {:.2}×",
                    t.success,
                    t.runs,
                    t.plan_ms_median,
                    t.path_length_median,
                    t.plan_ms_median / mine.plan_ms_median
                )?;
            }
            if let Some(v) = p.validity_agreement_with_fcl {
                write!(
                    out,
                    "\n  validity agrees with FCL on {} of {} states (4000 uniform, the rest 1e-3 \
                     either side of seagrasp's collision boundary; {} valid per FCL)",
                    v.agree, v.states, v.valid_fcl
                )?;
            }
            writeln!(out)?;
        }
        Ok(())
    }
}

/// Runs `bench plan`.
pub fn bench_plan(a: PlanBenchArgs) -> Result<()> {
    if a.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if !(a.time_s.is_finite() && a.time_s > 0.0) {
        bail!("--time-s must be positive, got {}", a.time_s);
    }
    let config = PlanBenchConfig {
        seeds: a.seeds,
        time_s: a.time_s,
        peer: a.peer.clone(),
        workdir: a.workdir.clone(),
    };
    let problems = plan_bench(&config, |_| {})?;
    let report = PlanBenchReport {
        seeds: a.seeds,
        problems: problems.iter().map(ProblemJson::from).collect(),
    };
    emit(&report, a.json)
}
