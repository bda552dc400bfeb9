//! Listings of the chapter "GNSS/INS integration": the loosely coupled error-state INS through a
//! tunnel (a GNSS outage), loosely against tightly coupled with only three satellites in view,
//! and the open-loop filter against the closed-loop one.
//!
//! Every run is simulated and seeded (`estimator_models::strapdown::simulate`, with pseudoranges
//! from `estimator_models::lever_arm::tight::simulate_pseudoranges`), so the chapter's tables and
//! figures are the same on every machine; `tests/gnss_ins.rs` checks them and their claims.
#![allow(non_snake_case)]

use std::fmt::Write;

use estimator_core::nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use estimator_core::noise::{AngleRandomWalk, GaussMarkov, VelocityRandomWalk};
use estimator_core::{Ekf, Result};
use estimator_models::lever_arm::tight::{
    simulate_pseudoranges, Observations, PseudorangeSim, TightIns,
};
use estimator_models::strapdown::{
    self, error_state, mechanise, simulate, Epoch, ImuNoise, Ins, Nominal, SimConfig, Switches,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::figure::{dashed, panel, plus_minus, series, spans, svg};

/// The simulated drive of the chapter: figures of eight at 50 Hz for `duration` seconds, the
/// default tactical-grade IMU and GNSS at 1 Hz, with the GNSS out over `outages`.
pub fn drive(duration: f64, outages: Vec<(f64, f64)>) -> SimConfig {
    SimConfig {
        duration,
        imu_rate: 50.0,
        outages,
        ..SimConfig::default()
    }
}

/// The prior σ of every filter of the chapter: 2 m of position, 0.1 m/s of velocity, 5 mrad of
/// tilt, 20 mrad of heading, and the IMU's own bias σ.
pub fn prior(noise: &ImuNoise) -> SVector<f64, 15> {
    Ins::initial_sigmas(
        2.0,
        0.1,
        5e-3,
        2e-2,
        noise.accel_bias.sigma(),
        noise.gyro_bias.sigma(),
    )
}

/// One recorded instant of a run: the time, the error (truth − estimate, in the error state's
/// coordinates) and the filter's σ of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Time (s).
    pub t: f64,
    /// Whether the GNSS is out at `t`.
    pub outage: bool,
    /// The error of the estimate (15 states).
    pub error: SVector<f64, 15>,
    /// The σ of each state, from P.
    pub sigma: SVector<f64, 15>,
}

/// A loosely coupled run: the records every `every` IMU samples and the NIS of every GNSS
/// position update.
#[derive(Debug, Clone, PartialEq)]
pub struct LooseRun {
    /// The records.
    pub records: Vec<Record>,
    /// The NIS of each position update (3 degrees of freedom).
    pub position_nis: Vec<f64>,
    /// The NIS of each velocity update (3 degrees of freedom).
    pub velocity_nis: Vec<f64>,
}

// ANCHOR: gnss_ins_loose_loop
/// The loosely coupled, closed-loop INS over the simulated `data` of `cfg`: at every epoch with
/// a GNSS fix, the antenna position and then its velocity are fused (each injected into the
/// nominal state and reset); then the IMU sample propagates the nominal state and P.
pub fn loose(cfg: &SimConfig, data: &[Epoch], ins: &mut Ins, every: usize) -> Result<LooseRun> {
    let mut run = LooseRun {
        records: Vec::new(),
        position_nis: Vec::new(),
        velocity_nis: Vec::new(),
    };
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if let Some(fix) = &e.gnss {
            let p = ins.update_position(&fix.lla, &fix.position_covariance(), &cfg.lever, None)?;
            let v =
                ins.update_velocity(&fix.velocity, &fix.velocity_covariance(), &cfg.lever, None)?;
            run.position_nis.push(p.innovation().nis);
            run.velocity_nis.push(v.innovation().nis);
        }
        if k % every == 0 {
            run.records.push(Record {
                t: e.t,
                outage: cfg.in_outage(e.t),
                error: ins.error_against(&e.truth),
                sigma: ins.covariance().diagonal().map(f64::sqrt),
            });
        }
        ins.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    Ok(run)
}
// ANCHOR_END: gnss_ins_loose_loop

/// The tunnel: 120 s of figures of eight with the GNSS out from 60 s to 90 s.
pub fn tunnel_config() -> SimConfig {
    drive(120.0, vec![(60.0, 90.0)])
}

/// The tunnel run of seed `seed`, a record every 0.2 s.
pub fn tunnel_run(seed: u64) -> Result<LooseRun> {
    let cfg = tunnel_config();
    let data = simulate(&cfg, seed)?;
    let sd = prior(&cfg.noise);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = data[0].truth.perturbed(&sd, &mut rng);
    let mut ins = Ins::new(start, sd, cfg.noise, Switches::ALL)?;
    loose(&cfg, &data, &mut ins, 10)
}

/// The share of the records of `run` (restricted to `keep`) whose error in state `i` is inside
/// ±3σ.
pub fn share_inside(records: &[Record], i: usize, keep: impl Fn(&Record) -> bool) -> f64 {
    let kept: Vec<&Record> = records.iter().filter(|r| keep(r)).collect();
    let inside = kept
        .iter()
        .filter(|r| r.error[i].abs() <= 3.0 * r.sigma[i])
        .count();
    inside as f64 / kept.len().max(1) as f64
}

/// The tunnel's printed output: the position error and 3σ every 5 s, the error at the end of
/// the outage, the share inside 3σ and the mean NIS.
pub fn tunnel_report(run: &LooseRun) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "    t  GNSS   err N    err E    err D  |   3σ N     3σ E     3σ D   (m)"
    );
    for r in run
        .records
        .iter()
        .filter(|r| (r.t * 5.0).round() as i64 % 25 == 0)
    {
        let _ = writeln!(
            s,
            "{:5.0}  {}  {:+7.3}  {:+7.3}  {:+7.3}  |  {:6.3}   {:6.3}   {:6.3}",
            r.t,
            if r.outage { "out" } else { " in" },
            r.error[0],
            r.error[1],
            r.error[2],
            3.0 * r.sigma[0],
            3.0 * r.sigma[1],
            3.0 * r.sigma[2]
        );
    }
    let last_out = run.records.iter().rfind(|r| r.outage).expect("an outage");
    let horizontal = last_out.error.fixed_rows::<2>(0).norm();
    let _ = writeln!(
        s,
        "\nAt the end of the outage (t = {:.1} s): horizontal error {:.2} m, 3σ of north {:.2} m, of east {:.2} m",
        last_out.t,
        horizontal,
        3.0 * last_out.sigma[0],
        3.0 * last_out.sigma[1]
    );
    for (name, i) in [("north", 0), ("east", 1), ("down", 2)] {
        let _ = writeln!(
            s,
            "Position {name}: {:.1} % of the records inside ±3σ",
            100.0 * share_inside(&run.records, i, |_| true)
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let _ = writeln!(
        s,
        "Mean NIS of the {} position updates {:.2}, of the velocity updates {:.2} (3 for a consistent filter)",
        run.position_nis.len(),
        mean(&run.position_nis),
        mean(&run.velocity_nis)
    );
    s
}

/// The tunnel figure: the north and east position errors with their ±3σ through the outage.
pub fn tunnel_figure(run: &LooseRun) -> String {
    let mut panels = Vec::new();
    for (name, i) in [("north", 0), ("east", 1)] {
        let err = run.records.iter().map(|r| (r.t, r.error[i])).collect();
        let bound = run
            .records
            .iter()
            .map(|r| (r.t, 3.0 * r.sigma[i]))
            .collect();
        panels.push(
            panel(
                &format!("{name} position error, GNSS out from 60 s to 90 s"),
                "t (s)",
                "error (m)",
                vec![
                    series(&format!("error {name}"), err),
                    plus_minus("±3σ", bound),
                ],
            )
            .with_shading(
                "GNSS outage",
                spans(run.records.iter().map(|r| (r.t, r.outage))),
            ),
        );
    }
    svg(&panels)
}

/// The pseudorange simulation of the chapter: σ 0.5 m (a carrier-smoothed code, so that the
/// fixes of σ 0.3 m horizontal that the loose filter gets are what a receiver could compute from
/// them with a good geometry), a 10° mask, the receiver clock 50 m and 0.3 m/s off at the start.
pub fn pseudorange_sim() -> PseudorangeSim {
    PseudorangeSim {
        sigma: 0.5,
        ..PseudorangeSim::default()
    }
}

/// The horizontal error and its σ at one instant of the comparison of [`few_satellites`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Horizontal {
    /// Time (s).
    pub t: f64,
    /// Loosely coupled (no fix from fewer than four satellites: dead reckoning): the
    /// horizontal error (m) and its σ (m, √(σ_N² + σ_E²)).
    pub loose: (f64, f64),
    /// Tightly coupled with three satellites.
    pub tight3: (f64, f64),
    /// Tightly coupled with two satellites.
    pub tight2: (f64, f64),
}

/// The error and horizontal σ of a tightly coupled filter against the truth.
fn tight_horizontal(ins: &TightIns, truth: &Nominal, clock: (f64, f64)) -> (f64, f64) {
    let e = ins.error_against(truth, clock);
    let P = ins.covariance();
    (e.fixed_rows::<2>(0).norm(), (P[(0, 0)] + P[(1, 1)]).sqrt())
}

/// The error and horizontal σ of a loosely coupled filter against the truth.
fn loose_horizontal(ins: &Ins, truth: &Nominal) -> (f64, f64) {
    let e = ins.error_against(truth);
    let P = ins.covariance();
    (e.fixed_rows::<2>(0).norm(), (P[(0, 0)] + P[(1, 1)]).sqrt())
}

// ANCHOR: gnss_ins_tight_epoch
/// Fuses the pseudoranges of one epoch `o` whose satellites `keep` lets through, one scalar
/// update each (the satellite placed at its transmit time from the filter's own antenna
/// estimate); returns how many were fused.
pub fn fuse_pseudoranges(
    ins: &mut TightIns,
    cfg: &SimConfig,
    o: &Observations,
    sigma: f64,
    keep: impl Fn(usize) -> bool,
) -> Result<usize> {
    let mut used = 0;
    for s in o.sats.iter().filter(|s| keep(s.index)) {
        ins.update_pseudorange_from(
            |tau| Some(s.orbit.state(o.t - tau).0),
            s.rho,
            sigma,
            &cfg.lever,
            None,
        )?;
        used += 1;
    }
    Ok(used)
}
// ANCHOR_END: gnss_ins_tight_epoch

/// Loosely against tightly coupled on one drive of `duration` s: both filters use every
/// satellite (the loose one its fixes) until `t0`; from then on only three satellites are in
/// view (the lowest-numbered three in view at `t0`), which gives the loose filter no fix at all
/// and the tight one three pseudoranges; a third filter is tight with two. A record every 5 s
/// from `t0`, and the satellites kept.
pub fn few_satellites(
    duration: f64,
    t0: f64,
    seed: u64,
) -> Result<(Vec<Horizontal>, Vec<usize>, usize)> {
    let cfg = drive(duration, Vec::new());
    let data = simulate(&cfg, seed)?;
    let sim = pseudorange_sim();
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
    let pr = simulate_pseudoranges(&cfg, &data, &sim, &mut rng)?;
    let sd = prior(&cfg.noise);
    let start = data[0].truth.perturbed(&sd, &mut rng);
    let mut loose = Ins::new(start, sd, cfg.noise, Switches::ALL)?;
    let tight_sd = TightIns::initial_sigmas(&sd, 100.0, 1.0);
    let mut tight = TightIns::new(start, (0.0, 0.0), tight_sd, cfg.noise, Switches::ALL)?;
    let k0 = (t0 * cfg.imu_rate).round() as usize;
    let in_view = pr
        .epochs
        .iter()
        .find(|o| o.k >= k0)
        .map_or(0, |o| o.sats.len());
    let three: Vec<usize> = pr
        .epochs
        .iter()
        .find(|o| o.k >= k0)
        .map(|o| o.sats.iter().take(3).map(|s| s.index).collect())
        .unwrap_or_default();
    let mut tight2 = None;
    let mut out = Vec::new();
    let mut epochs = pr.epochs.iter().peekable();
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if k == k0 {
            tight2 = Some(tight.clone());
        }
        if let Some(o) = epochs.next_if(|o| o.k == k) {
            if k < k0 {
                let fix = e.gnss.as_ref().expect("a fix at every GNSS epoch");
                loose.update_position(&fix.lla, &fix.position_covariance(), &cfg.lever, None)?;
                loose.update_velocity(
                    &fix.velocity,
                    &fix.velocity_covariance(),
                    &cfg.lever,
                    None,
                )?;
                fuse_pseudoranges(&mut tight, &cfg, o, sim.sigma, |_| true)?;
            } else {
                fuse_pseudoranges(&mut tight, &cfg, o, sim.sigma, |i| three.contains(&i))?;
                let two = tight2.as_mut().expect("set at k0");
                fuse_pseudoranges(two, &cfg, o, sim.sigma, |i| three[..2].contains(&i))?;
            }
        }
        if k >= k0 && (k - k0).is_multiple_of(5 * cfg.imu_rate as usize) {
            let clock = pr.clock[k];
            out.push(Horizontal {
                t: e.t,
                loose: loose_horizontal(&loose, &e.truth),
                tight3: tight_horizontal(&tight, &e.truth, clock),
                tight2: tight_horizontal(tight2.as_ref().expect("set at k0"), &e.truth, clock),
            });
        }
        loose.predict(&e.f, &e.w, cfg.imu_dt())?;
        tight.predict(&e.f, &e.w, cfg.imu_dt())?;
        if let Some(two) = tight2.as_mut() {
            two.predict(&e.f, &e.w, cfg.imu_dt())?;
        }
    }
    Ok((out, three, in_view))
}

/// The comparison of [`few_satellites`] as a table.
pub fn few_satellites_report(
    rows: &[Horizontal],
    kept: &[usize],
    in_view: usize,
    t0: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "From t = {t0:.0} s only satellites {kept:?} of the {in_view} in view are received.\n"
    );
    let _ = writeln!(
        s,
        "    t   loose (no fix)      tight, 3 sats      tight, 2 sats    horizontal error / σ (m)"
    );
    for r in rows
        .iter()
        .filter(|r| ((r.t - t0) / 5.0).round() as i64 % 3 == 0)
    {
        let _ = writeln!(
            s,
            "{:5.0}   {:7.2} / {:6.2}    {:6.2} / {:5.2}     {:6.2} / {:5.2}",
            r.t, r.loose.0, r.loose.1, r.tight3.0, r.tight3.1, r.tight2.0, r.tight2.1
        );
    }
    s
}

/// The comparison of [`few_satellites`] as a figure: the horizontal error of each filter.
pub fn few_satellites_figure(rows: &[Horizontal]) -> String {
    let line = |f: fn(&Horizontal) -> f64| rows.iter().map(|r| (r.t, f(r))).collect();
    svg(&[panel(
        "horizontal error with only three (or two) satellites in view",
        "t (s)",
        "error (m)",
        vec![
            series("loose: no fix, dead reckoning", line(|r| r.loose.0)),
            series("tight, 3 satellites", line(|r| r.tight3.0)),
            series("tight, 2 satellites", line(|r| r.tight2.0)),
            dashed("tight, 3 satellites: 3σ", line(|r| 3.0 * r.tight3.1)),
        ],
    )])
}

// ANCHOR: gnss_ins_open_loop
/// The open-loop error-state filter: the nominal state is propagated by the mechanisation with
/// the raw IMU and never corrected; the 15-state EKF carries the whole error estimate δx̂, and
/// the navigation solution is the nominal state corrected by it on output.
#[derive(Debug, Clone)]
pub struct OpenLoop {
    /// The free-running nominal state (biases stay zero).
    pub nominal: Nominal,
    /// The EKF on the error δx of the nominal state.
    pub ekf: Ekf<15>,
    noise: ImuNoise,
    w: Vector3<f64>,
}

impl OpenLoop {
    /// A filter at `nominal` with the initial error σ `sigmas`.
    pub fn new(nominal: Nominal, sigmas: SVector<f64, 15>, noise: ImuNoise) -> Result<OpenLoop> {
        let P0 = SMatrix::<f64, 15, 15>::from_diagonal(&sigmas.component_mul(&sigmas));
        Ok(OpenLoop {
            nominal,
            ekf: Ekf::new(SVector::zeros(), P0)?,
            noise,
            w: Vector3::zeros(),
        })
    }

    /// Propagates δx̂ and P through the error model at the (uncorrected) nominal state, then the
    /// nominal state through the mechanisation.
    pub fn predict(&mut self, f: &Vector3<f64>, w: &Vector3<f64>, dt: f64) -> Result<()> {
        // The nominal biases stay zero, so `f` goes into the error model as it is.
        let params = strapdown::step_params(&self.nominal, &self.noise, Switches::ALL, f, dt)?;
        let noise = self.noise.process_noise(dt)?;
        self.ekf
            .predict(&error_state::Step, &SVector::zeros(), &params, &noise)?;
        self.nominal = mechanise(&self.nominal, f, w, dt, Switches::ALL);
        self.w = *w;
        Ok(())
    }

    /// Fuses a GNSS antenna position and velocity; δx̂ is kept, not injected.
    pub fn update(
        &mut self,
        lla: &Vector3<f64>,
        v: &Vector3<f64>,
        Rp: &Matrix3<f64>,
        Rv: &Matrix3<f64>,
        lever: &Vector3<f64>,
    ) -> Result<()> {
        let n = self.nominal;
        let c = n.rotation();
        let z = n.ned_offset_of(lla);
        let params = error_state::PositionParams { c, lever: *lever };
        self.ekf.update(&error_state::Position, &z, &params, Rp)?;
        let (wie, wen) = n.rates(Switches::ALL);
        let params = error_state::VelocityParams {
            c,
            w: self.w,
            w_in: wie + wen,
            lever: *lever,
        };
        self.ekf
            .update(&error_state::Velocity, &(v - n.v), &params, Rv)?;
        Ok(())
    }

    /// The error of the output (nominal corrected by δx̂) against the truth.
    pub fn error_against(&self, truth: &Nominal) -> SVector<f64, 15> {
        self.nominal.error_to(truth) - self.ekf.state()
    }
}
// ANCHOR_END: gnss_ins_open_loop

/// A MEMS-grade IMU with a gyro bias of σ `gyro_bias` °/h: VRW 0.2 m/s/√h, ARW 0.5 °/√h,
/// accelerometer bias 2 mg, both biases Gauss–Markov with τ = 1 h.
pub fn mems(gyro_bias: f64) -> ImuNoise {
    ImuNoise {
        vrw: VelocityRandomWalk::mps_per_sqrt_hour(0.2).expect("a valid figure"),
        arw: AngleRandomWalk::deg_per_sqrt_hour(0.5).expect("a valid figure"),
        accel_bias: GaussMarkov::accel_bias_micro_g(2000.0, 3600.0).expect("a valid figure"),
        gyro_bias: GaussMarkov::gyro_bias_deg_per_hour(gyro_bias, 3600.0).expect("a valid figure"),
    }
}

/// The summary of one loop variant in [`open_vs_closed`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSummary {
    /// RMS horizontal position error over the whole run (m).
    pub rms_horizontal: f64,
    /// The largest attitude error (rad).
    pub max_attitude: f64,
    /// The share of position and attitude errors inside ±3σ.
    pub inside: f64,
    /// The largest size of the error estimate the filter carries: |δp̂| (m) and |δθ̂| (rad) (zero
    /// in closed loop, where it is reset at every update).
    pub carried: (f64, f64),
}

/// Open against closed loop with the MEMS IMU of [`mems`] (gyro bias σ `gyro_bias` °/h) on a
/// drive of `duration` s with the IMU at 25 Hz and GNSS at 1 Hz, both from the same start and
/// data. Records every second.
pub fn open_vs_closed(
    duration: f64,
    gyro_bias: f64,
    seed: u64,
) -> Result<(LoopSummary, LoopSummary)> {
    let cfg = SimConfig {
        noise: mems(gyro_bias),
        imu_rate: 25.0,
        ..drive(duration, Vec::new())
    };
    let data = simulate(&cfg, seed)?;
    let sd = prior(&cfg.noise);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = data[0].truth.perturbed(&sd, &mut rng);
    let mut closed = Ins::new(start, sd, cfg.noise, Switches::ALL)?;
    let mut open = OpenLoop::new(start, sd, cfg.noise)?;
    let mut acc = [(0.0, 0.0, 0usize, 0usize, (0.0f64, 0.0f64)); 2];
    let every = cfg.imu_rate as usize;
    let mut n = 0;
    for (k, e) in data[..data.len() - 1].iter().enumerate() {
        if let Some(fix) = &e.gnss {
            let (Rp, Rv) = (fix.position_covariance(), fix.velocity_covariance());
            closed.update_position(&fix.lla, &Rp, &cfg.lever, None)?;
            closed.update_velocity(&fix.velocity, &Rv, &cfg.lever, None)?;
            open.update(&fix.lla, &fix.velocity, &Rp, &Rv, &cfg.lever)?;
        }
        if k % every == 0 {
            n += 1;
            let x = *open.ekf.state();
            let pairs = [
                (
                    closed.error_against(&e.truth),
                    *closed.covariance(),
                    (0.0, 0.0),
                ),
                (
                    open.error_against(&e.truth),
                    *open.ekf.covariance(),
                    (x.fixed_rows::<3>(0).norm(), x.fixed_rows::<3>(6).norm()),
                ),
            ];
            for (a, (err, P, carried)) in acc.iter_mut().zip(pairs) {
                a.0 += err.fixed_rows::<2>(0).norm_squared();
                a.1 = f64::max(a.1, err.fixed_rows::<3>(6).norm());
                for i in (0..3).chain(6..9) {
                    a.2 += usize::from(err[i].abs() <= 3.0 * P[(i, i)].sqrt());
                    a.3 += 1;
                }
                a.4 = (a.4 .0.max(carried.0), a.4 .1.max(carried.1));
            }
        }
        closed.predict(&e.f, &e.w, cfg.imu_dt())?;
        open.predict(&e.f, &e.w, cfg.imu_dt())?;
    }
    let summary = |a: (f64, f64, usize, usize, (f64, f64))| LoopSummary {
        rms_horizontal: (a.0 / n as f64).sqrt(),
        max_attitude: a.1,
        inside: a.2 as f64 / a.3 as f64,
        carried: a.4,
    };
    Ok((summary(acc[0]), summary(acc[1])))
}

/// The table of [`open_vs_closed`]: one pair of rows (closed, open) per gyro bias.
pub fn open_vs_closed_report(duration: f64, rows: &[(f64, LoopSummary, LoopSummary)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{duration:.0} s of figures of eight, MEMS IMU at 25 Hz (accelerometer bias 2 mg), GNSS at 1 Hz, same data for both loops\n"
    );
    let _ = writeln!(
        s,
        "gyro bias  loop      RMS horizontal   max attitude   inside ±3σ   largest δx̂ carried"
    );
    let _ = writeln!(
        s,
        "(°/h)                error (m)        error (mrad)   (p and θ)    |δp̂| (km)  |δθ̂| (mrad)"
    );
    for (bias, closed, open) in rows {
        for (name, l) in [("closed", closed), ("open  ", open)] {
            let _ = writeln!(
                s,
                "{:6.0}     {name}   {:9.3}        {:9.1}      {:6.1} %     {:7.2}   {:9.1}",
                bias,
                l.rms_horizontal,
                1e3 * l.max_attitude,
                100.0 * l.inside,
                1e-3 * l.carried.0,
                1e3 * l.carried.1
            );
        }
    }
    s
}

/// The 15-state error model's Jacobians as a page: F's pattern, the blocks of F that carry the
/// physics (from the model's own `SYMBOLIC`), and the GNSS position measurement's H.
pub fn jacobians_page() -> String {
    use estimator_core::symbolic::Kind;
    let step = error_state::SYMBOLIC
        .iter()
        .find(|f| f.kind == Kind::Process)
        .expect("the error model has a process");
    let F = step.jacobian("F").expect("the process has F");
    let G = step.jacobian("G").expect("the process has G");
    let mut s = String::from(
        "<!-- Generated by book/listings/tests/gnss_ins.rs from estimator_models::strapdown::error_state::SYMBOLIC; do not edit. -->\n\n",
    );
    s.push_str(crate::jacobians::PATTERN_LEGEND);
    let _ = writeln!(
        s,
        "**process `{}({})`**: {} floating-point operations for the value and its Jacobians, after CSE.\n",
        step.name,
        step.params.join(", "),
        step.operations
    );
    let _ = writeln!(
        s,
        "F = ∂f/∂x: {}×{}, {} structural nonzeros (rows and columns {}):\n",
        F.rows(),
        F.cols(),
        F.nonzeros(),
        F.row_names.join(", ")
    );
    let _ = writeln!(s, "```text\n{}```\n", F.pattern());
    let blocks: [(&str, usize, usize); 5] = [
        ("F_{\\delta p\\,\\delta v}", 0, 3),
        ("F_{\\delta v\\,\\delta\\theta}", 3, 6),
        ("F_{\\delta v\\,\\delta b_a}", 3, 9),
        ("F_{\\delta\\theta\\,\\delta\\theta}", 6, 6),
        ("F_{\\delta\\theta\\,\\delta b_g}", 6, 12),
    ];
    let _ = writeln!(
        s,
        "Five of its 3×3 blocks, as the macro derived them (row block, column block; `c` is Ĉ, `f` the bias-corrected specific force):\n"
    );
    for (name, r, c) in blocks {
        let _ = writeln!(s, "$$\n{name} = {}\n$$\n", block_latex(F, r, c, 3, 3));
    }
    let _ = writeln!(
        s,
        "G = ∂f/∂u: {}×{}, {} structural nonzeros (columns {}):\n",
        G.rows(),
        G.cols(),
        G.nonzeros(),
        G.col_names.join(", ")
    );
    let _ = writeln!(s, "```text\n{}```\n", G.pattern());
    let position: Vec<_> = error_state::SYMBOLIC
        .iter()
        .filter(|f| f.name == "position")
        .copied()
        .collect();
    crate::jacobians::case_section(
        &mut s,
        "The GNSS position measurement",
        "estimator_models::strapdown::error_state::position",
        &position,
    );
    while s.ends_with("\n\n") {
        s.pop();
    }
    s
}

/// The `rows`×`cols` block of `J` at (`r0`, `c0`) as a LaTeX `bmatrix`.
pub fn block_latex(
    J: &estimator_core::symbolic::Jacobian,
    r0: usize,
    c0: usize,
    rows: usize,
    cols: usize,
) -> String {
    let mut s = String::from("\\begin{bmatrix}\n");
    for r in r0..r0 + rows {
        let row: Vec<&str> = (c0..c0 + cols)
            .map(|c| J.get(r, c).map_or("0", |e| e.expr.latex))
            .collect();
        s.push_str(&row.join(" & "));
        s.push_str(if r + 1 < r0 + rows { " \\\\\n" } else { "\n" });
    }
    s.push_str("\\end{bmatrix}");
    s
}

/// The NEES of the position error (3 degrees of freedom) at the end of a short outage, one
/// value per seed: 40 s of figures of eight at 25 Hz, the GNSS out from 20 s to 35 s, the
/// filter started with an error drawn from its P0. For a consistent filter the mean over N
/// seeds is χ²(3N)/N.
pub fn outage_nees(seeds: std::ops::Range<u64>) -> Result<Vec<f64>> {
    let cfg = SimConfig {
        imu_rate: 25.0,
        ..drive(40.0, vec![(20.0, 35.0)])
    };
    let sd = prior(&cfg.noise);
    let mut out = Vec::new();
    for seed in seeds {
        let data = simulate(&cfg, seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let start = data[0].truth.perturbed(&sd, &mut rng);
        let mut ins = Ins::new(start, sd, cfg.noise, Switches::ALL)?;
        let end = (35.0 * cfg.imu_rate) as usize - 1;
        loose(&cfg, &data[..=end + 1], &mut ins, usize::MAX)?;
        let e = ins.error_against(&data[end + 1].truth);
        let P = ins.covariance().fixed_view::<3, 3>(0, 0).into_owned();
        out.push(estimator_core::consistency::nees(
            &e.fixed_rows::<3>(0).into_owned(),
            &Vector3::zeros(),
            &P,
        )?);
    }
    Ok(out)
}
