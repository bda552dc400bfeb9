//! The tightly coupled GNSS/INS of `estimator_models::lever_arm::tight`: the strapdown 15-state
//! closed-loop error-state filter with the receiver clock bias and drift as two more states
//! ([`TightIns`], 17 in all), fusing raw pseudoranges instead of GNSS fixes.
//!
//! The log has a row at every IMU epoch; at a GNSS epoch one row per satellite in view, all at
//! the same `t` with the same IMU reading (rows of one time are fused in order, with no
//! prediction between them). A pseudorange row carries the satellite's ECEF position
//! `sat_x, sat_y, sat_z` (m) and velocity `sat_vx, sat_vy, sat_vz` (m/s) at the row's time,
//! the receive time, in the ECEF frame of that time. The filter puts the satellite at the
//! signal's transmit time itself: it iterates the travel time τ from its own antenna estimate
//! with the satellite at s(t − τ) ≈ s − ṡ τ (first order; the neglected ½ a τ² is a few
//! millimetres for a GPS orbit, whose ECEF acceleration is under 1.5 m/s² and τ under 0.09 s)
//! and applies the Earth's rotation during the travel, the Sagnac correction
//! ([`TightIns::update_pseudorange_from`]). The simulator writes the exact receive-time
//! position and velocity of its orbits and computes the pseudoranges from the exact transmit
//! time positions ([`tight::simulate_pseudoranges`]), so the columns mean what the filter
//! assumes.
//!
//! The log's states are the strapdown INS's (see [`crate::registry_ins`]), then the clock bias
//! `clock_b` = c·δt (m) and drift `clock_d` = c·δṫ (m/s). The NEES is the filter's own, of
//! [`TightIns::error_against`] against the 17×17 P.
#![allow(non_snake_case)]

use estimator_core::nalgebra::Vector3;
use estimator_models::gnss::geodesy::geodetic_to_ecef;
use estimator_models::gnss::geodesy::Geodetic;
use estimator_models::lever_arm::tight::{self, error_state as es, PseudorangeSim, TightIns};
use estimator_models::strapdown::{self, Nominal, Switches};

use crate::entry::explain_by_spec;
use crate::registry::{
    at_row, vars, Info, Log, Model, Progress, RunResult, SensorInfo, Sim, SimOptions,
};
use crate::registry_ins::{
    imu_inputs, imu_noise, initial_sigmas, ins_filter, ins_states, ins_tuning, origin, outcome,
    run_ins, sim_config, start, truth_row, InsTuning, LeverTuning, STATES,
};
use crate::tuning::{typed_tuning, Tuning};
use crate::CliError;

/// The tightly coupled GNSS/INS model.
pub struct Tight;

typed_tuning! {
    /// The receiver clock's keys and the pseudorange's σ (the others are the strapdown's).
    #[derive(Debug, Clone, PartialEq)]
    struct ClockTuning {
        /// initial receiver clock bias c·δt (m)
        b: f64 = "x0.clock_b" => sim.clock0.0,
        /// initial receiver clock drift c·δṫ (m/s)
        d: f64 = "x0.clock_d" => sim.clock0.1,
        /// initial σ of the clock bias (m)
        sigma_b: f64 = "sigma0.clock_b" => 30.0,
        /// initial σ of the clock drift (m/s)
        sigma_d: f64 = "sigma0.clock_d" => 1.0,
        /// pseudorange σ (m); the clock's noise is the library's TCXO densities (fixed)
        pseudorange: f64 = "r.pseudorange" => sim.sigma,
    }
    /// The simulator's clock and pseudorange σ.
    defaults {
        let sim = PseudorangeSim::default();
    }
}

/// The clock's components as states.
const CLOCK: [&str; 2] = ["clock_b", "clock_d"];

/// The satellite columns of a pseudorange row.
const SAT: [&str; 6] = ["sat_x", "sat_y", "sat_z", "sat_vx", "sat_vy", "sat_vz"];

/// The stream of the pseudorange draws, apart from the strapdown simulator's.
const PSEUDORANGE_STREAM: u64 = 0x7469_6768_7450_5253;

fn info() -> &'static Info {
    static INFO: std::sync::OnceLock<Info> = std::sync::OnceLock::new();
    INFO.get_or_init(|| Info {
        name: "tight",
        description: "tightly coupled GNSS/INS, 17-state error-state EKF (the strapdown 15 \
                      and the receiver clock bias and drift) with the IMU as input and raw \
                      pseudoranges (1 Hz): one row per satellite and epoch with the \
                      satellite's ECEF position and velocity at the receive time; the \
                      filter applies the travel time and the Sagnac correction",
        states: ins_states(&CLOCK, &["m", "m/s"]),
        inputs: imu_inputs(),
        sensors: vec![SensorInfo {
            function: "pseudorange",
            columns: vars(&["pseudorange"], &["m"]),
            extra: vars(&SAT, &["m", "m", "m", "m/s", "m/s", "m/s"]),
        }],
        symbolic: es::SYMBOLIC.to_vec(),
    })
}

ins_filter!(TightIns, es::State::DIM);

impl Model for Tight {
    fn info(&self) -> &Info {
        info()
    }

    fn tuning(&self) -> Tuning {
        // The fixes' σ are not this filter's; the pseudorange's σ is.
        ins_tuning([ClockTuning::default().keys(), LeverTuning::default().keys()])
    }

    explain_by_spec!(es);

    fn simulate(&self, opts: &SimOptions) -> Result<Sim, CliError> {
        use rand::SeedableRng;
        let cfg = sim_config(opts)?;
        let data = strapdown::simulate(&cfg, opts.seed)?;
        let mut rng = rand::rngs::StdRng::seed_from_u64(opts.seed ^ PSEUDORANGE_STREAM);
        let sim = PseudorangeSim::default();
        let obs = tight::simulate_pseudoranges(&cfg, &data, &sim, &mut rng)?;
        let o = Nominal::at_rest(cfg.start.x, cfg.start.y, cfg.start.z);
        let mut epochs = obs.epochs.iter().peekable();
        let mut out = Vec::with_capacity(data.len());
        for (k, e) in data.iter().enumerate() {
            let mut head: Vec<Option<f64>> = vec![Some(e.t)];
            head.extend(e.f.iter().chain(e.w.iter()).map(|&v| Some(v)));
            let mut truth: Vec<Option<f64>> =
                truth_row(&o, &e.truth).into_iter().map(Some).collect();
            truth.extend([Some(obs.clock[k].0), Some(obs.clock[k].1)]);
            let sats = match epochs.next_if(|g| g.k == k) {
                Some(g) if !opts.out(e.t) => g.sats.as_slice(),
                _ => &[],
            };
            if sats.is_empty() {
                let mut r = head.clone();
                r.extend(std::iter::repeat_n(None, 1 + SAT.len()));
                r.extend(truth.iter().copied());
                out.push(r);
            }
            for s in sats {
                let (p, v) = s.orbit.state(e.t);
                let mut r = head.clone();
                r.push(Some(s.rho));
                r.extend(p.iter().chain(v.iter()).map(|&v| Some(v)));
                r.extend(truth.iter().copied());
                out.push(r);
            }
        }
        let mut columns: Vec<String> = ["t", "fx", "fy", "fz", "wx", "wy", "wz", "pseudorange"]
            .iter()
            .chain(SAT.iter())
            .map(|s| s.to_string())
            .collect();
        columns.extend(
            STATES
                .iter()
                .chain(CLOCK.iter())
                .map(|s| format!("true_{s}")),
        );
        Ok(Sim { columns, rows: out })
    }

    fn run(&self, log: &Log, tuning: &Tuning, progress: Progress<'_>) -> RunResult {
        let t = InsTuning::from_tuning(tuning)?;
        let c = ClockTuning::from_tuning(tuning)?;
        let (o, x0, noise) = (origin(&t), start(&t), imu_noise(&t)?);
        let sigmas = TightIns::initial_sigmas(&initial_sigmas(&t), c.sigma_b, c.sigma_d);
        let clock0 = (c.b, c.d);
        let lever = Vector3::from(LeverTuning::from_tuning(tuning)?.lever);
        let sigma = c.pseudorange;
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(CliError::Usage(format!(
                "r.pseudorange = {sigma}: a σ (m), finite and positive"
            )));
        }
        let gate = tuning.gate()?;
        let name = self.info().name;
        let ins = TightIns::new(x0, clock0, sigmas, noise, Switches::ALL)
            .map_err(|e| at_row(name, log, 0, e))?;
        let fuse = |ins: &mut TightIns, k: usize| {
            let Some(z) = &log.z[k][0] else {
                return Ok(vec![None]);
            };
            let (rho, sat) = (z[0], &z[1..]);
            let s = Vector3::new(sat[0], sat[1], sat[2]);
            let sv = Vector3::new(sat[3], sat[4], sat[5]);
            check_satellite(&s, ins).map_err(|m| at_row(name, log, k, m))?;
            let g = ins
                .update_pseudorange_from(
                    |tau| Some(s - sv * tau),
                    rho,
                    sigma,
                    &lever,
                    gate.as_ref(),
                )
                .map_err(|e| at_row(name, log, k, e))?;
            Ok(vec![Some(outcome(g))])
        };
        let error =
            |ins: &TightIns, n: &Nominal, clock: &[f64]| ins.error_against(n, (clock[0], clock[1]));
        let clock = |ins: &TightIns| {
            let (b, d) = ins.clock();
            vec![b, d]
        };
        run_ins(name, log, progress, &o, ins, fuse, error, clock)
    }
}

/// A satellite position the travel-time iteration can work with: well away from the antenna
/// (a position at the receiver, in the wrong units or frame, would give a meaningless range).
fn check_satellite(s: &Vector3<f64>, ins: &TightIns) -> Result<(), String> {
    let n = ins.nominal();
    let r = geodetic_to_ecef(&Geodetic {
        lat: n.lat,
        lon: n.lon,
        h: n.h,
    });
    let d = (s - r).norm();
    if d < 1.0e5 {
        return Err(format!(
            "the satellite ({:.1}, {:.1}, {:.1}) m is {d:.1} m from the receiver; sat_x, sat_y, \
             sat_z are its ECEF position in metres",
            s.x, s.y, s.z
        ));
    }
    Ok(())
}
