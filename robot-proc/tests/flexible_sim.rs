//! Pins the time integration of the flexible TX200 (generalized-α through `RobotSimulator`): start at the static
//! equilibrium; constant TCP force settles to the compliance prediction (within 1 %); undamped free vibration with
//! ρ∞ = 1 conserves energy (< 0.1 %) and oscillates at the lowest eigenfrequency (within 2 %); second-order
//! convergence; numerical dissipation growing as ρ∞ falls; stiff limit tracks the setpoints within 1 µm.

use nalgebra::{Isometry3, Vector3, Vector6};
use robot_proc::flexible::analyse::linearise;
use robot_proc::flexible::dynamics::{forward_kinematics, set_state, tcp_pose};
use robot_proc::flexible::integrator::IntegratorParams;
use robot_proc::flexible::{FlexibleData, FlexibleModel, FlexibleRobot, FreeVector};
use robot_proc::{RobotSimulator, TcpCommand, Wrench};

const CASE_Q_DEG: [f64; 6] = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0];

fn case_q() -> Vector6<f64> {
    Vector6::from(CASE_Q_DEG.map(f64::to_radians))
}

fn rigid_pose(model: &FlexibleModel, q: &Vector6<f64>) -> Isometry3<f64> {
    let mut d = FlexibleData::new(model);
    let z = FreeVector::zeros();
    set_state(
        model,
        &mut d,
        q,
        &Vector6::zeros(),
        &Vector6::zeros(),
        &z,
        &z,
        &z,
    );
    forward_kinematics(model, &mut d);
    tcp_pose(model, &d)
}

fn hold(pose: Isometry3<f64>) -> TcpCommand {
    TcpCommand {
        pose,
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
    }
}

fn robot(model: FlexibleModel, rho_inf: f64) -> FlexibleRobot {
    FlexibleRobot::new(
        model,
        IntegratorParams {
            rho_inf,
            ..IntegratorParams::default()
        },
    )
    .unwrap()
}

#[test]
fn start_is_static_equilibrium() {
    let model = FlexibleModel::tx200_default().unwrap();
    let cmd = hold(rigid_pose(&model, &case_q()));
    let mut r = robot(model, 0.8);
    let s0 = r.start(&cmd, 1e-4).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        let s = r.step(&cmd, &Wrench::default()).unwrap();
        worst = worst.max((s.pose.translation.vector - s0.pose.translation.vector).amax());
    }
    // A drop from the undeformed shape would move the TCP by the gravity sag (≈ 1.6 mm).
    assert!(
        worst < 1e-9,
        "TCP drift from the initial equilibrium: {worst} m"
    );
    let sag = (s0.pose.translation.vector - cmd.pose.translation.vector).norm();
    assert!(sag > 1e-4, "gravity sag {sag} m should be visible");
}

#[test]
fn constant_tcp_force_settles_to_compliance_prediction() {
    let model = FlexibleModel::tx200_default()
        .unwrap()
        .with_damping_scaled(10.0);
    let q = case_q();
    let lin = linearise(&model, &mut FlexibleData::new(&model), &q).unwrap();
    let w = Wrench {
        force: Vector3::new(60.0, 200.0, -120.0),
        moment: Vector3::zeros(),
    };
    let predicted = lin.deflection(&w).unwrap().fixed_rows::<3>(0).into_owned();
    let cmd = hold(rigid_pose(&model, &q));
    let mut r = robot(model, 0.8);
    let dt = 5e-4;
    let s0 = r.start(&cmd, dt).unwrap();
    let (ramp, total) = (0.4, 2.5);
    let n = (total / dt) as usize;
    let mut last = s0;
    for k in 1..=n {
        let t = k as f64 * dt;
        let f = if t < ramp {
            0.5 - 0.5 * (std::f64::consts::PI * t / ramp).cos()
        } else {
            1.0
        };
        let wk = Wrench {
            force: w.force * f,
            moment: w.moment * f,
        };
        last = r.step(&cmd, &wk).unwrap();
    }
    let sim = last.pose.translation.vector - s0.pose.translation.vector;
    let rel = (sim - predicted).norm() / predicted.norm();
    println!("simulated {sim:?} predicted {predicted:?} rel {rel:e}");
    assert!(rel < 0.01, "relative deviation {rel}");
    assert!(
        last.linear_velocity.norm() < 1e-6,
        "not settled: {:?}",
        last.linear_velocity
    );
}

/// Free vibration in the lowest mode, undamped, ρ∞ = 1: returns (energy drift relative to the oscillation energy,
/// measured frequency, predicted frequency).
fn free_vibration(dt: f64, duration: f64) -> (f64, f64, f64) {
    let model = FlexibleModel::tx200_default()
        .unwrap()
        .with_damping_scaled(0.0);
    let q = case_q();
    let lin = linearise(&model, &mut FlexibleData::new(&model), &q).unwrap();
    let (w, phi) = lin.modes().unwrap();
    let f1 = w[0] / std::f64::consts::TAU;
    let mode = phi.column(0).into_owned();
    let cmd = hold(rigid_pose(&model, &q));
    let mut r = robot(model, 1.0);
    r.start(&cmd, dt).unwrap();
    let x_eq = r.free_state().x;
    let e_eq = r.energy();
    // Amplitude: 1e-4 rad on the largest modal component.
    let x0 = x_eq + mode * (1e-4 / mode.amax());
    r.set_free_state(x0, FreeVector::zeros()).unwrap();
    let e0 = r.energy();
    let m_mode = lin.mass * mode;
    let modal = |x: &FreeVector| m_mode.dot(&(x - x_eq));
    let n = (duration / dt).round() as usize;
    let mut drift: f64 = 0.0;
    let mut prev = modal(&x0);
    let mut crossings = Vec::new();
    for k in 1..=n {
        r.step(&cmd, &Wrench::default()).unwrap();
        let e = r.energy();
        drift = drift.max(((e - e_eq) - (e0 - e_eq)).abs() / (e0 - e_eq));
        let c = modal(&r.free_state().x);
        if prev > 0.0 && c <= 0.0 || prev < 0.0 && c >= 0.0 {
            // Linear interpolation of the crossing time.
            crossings.push((k as f64 - 1.0 + prev / (prev - c)) * dt);
        }
        prev = c;
    }
    let periods = (crossings.len() - 1) as f64 / 2.0;
    let measured = periods / (crossings[crossings.len() - 1] - crossings[0]);
    (drift, measured, f1)
}

#[test]
fn undamped_free_vibration_conserves_energy_at_lowest_frequency() {
    let (drift, measured, f1) = free_vibration(1e-4, 1.0);
    println!("energy drift {drift:e}, measured {measured} Hz, predicted {f1} Hz");
    assert!(drift < 1e-3, "energy drift {drift}");
    assert!(
        (measured - f1).abs() / f1 < 0.02,
        "measured {measured} Hz vs {f1} Hz"
    );
}

/// Final free state after `duration` of damped free vibration from a multi-mode initial condition.
fn transient(dt: f64, duration: f64, rho_inf: f64) -> FreeVector {
    let model = FlexibleModel::tx200_default().unwrap();
    let q = case_q();
    let lin = linearise(&model, &mut FlexibleData::new(&model), &q).unwrap();
    let (_, phi) = lin.modes().unwrap();
    let cmd = hold(rigid_pose(&model, &q));
    let mut r = robot(model, rho_inf);
    r.start(&cmd, dt).unwrap();
    let x_eq = r.free_state().x;
    let mut dx = FreeVector::zeros();
    for k in 0..4 {
        let m = phi.column(k).into_owned();
        dx += m * (1e-4 / m.amax() / (k + 1) as f64);
    }
    r.set_free_state(x_eq + dx, FreeVector::zeros()).unwrap();
    let n = (duration / dt).round() as usize;
    for _ in 0..n {
        r.step(&cmd, &Wrench::default()).unwrap();
    }
    r.free_state().x
}

#[test]
fn generalized_alpha_is_second_order() {
    let t = 0.04;
    let reference = transient(2.5e-5, t, 0.8);
    let errs: Vec<f64> = [4e-4, 2e-4, 1e-4]
        .iter()
        .map(|&dt| (transient(dt, t, 0.8) - reference).amax())
        .collect();
    let r1 = errs[0] / errs[1];
    let r2 = errs[1] / errs[2];
    println!("errors {errs:?}, ratios {r1} {r2}");
    assert!(
        (3.3..4.8).contains(&r1) && (3.3..4.8).contains(&r2),
        "ratios {r1} {r2}"
    );
}

#[test]
fn numerical_dissipation_grows_as_rho_inf_falls() {
    // Undamped model, coarse step (ω dt ≫ 1 for the stiff modes): the high-frequency energy must decay faster
    // for smaller ρ∞, and not at all for ρ∞ = 1.
    let model = FlexibleModel::tx200_default()
        .unwrap()
        .with_damping_scaled(0.0);
    let q = case_q();
    let lin = linearise(&model, &mut FlexibleData::new(&model), &q).unwrap();
    let (w, phi) = lin.modes().unwrap();
    let top = phi.column(29).into_owned();
    let dt = 2e-3;
    assert!(w[29] * dt > 10.0, "highest mode ω dt = {}", w[29] * dt);
    let cmd = hold(rigid_pose(&model, &q));
    let m_top = lin.mass * top;
    // Energy in the top mode from its modal coordinate (mass-normalised shape): ½(η̇² + ω²η²).
    let modal_energy = |r: &FlexibleRobot, x_eq: &FreeVector| {
        let s = r.free_state();
        let eta = m_top.dot(&(s.x - x_eq));
        let etad = m_top.dot(&s.xd);
        0.5 * (etad * etad + w[29] * w[29] * eta * eta)
    };
    let mut remaining = Vec::new();
    for rho in [1.0, 0.8, 0.5, 0.2, 0.0] {
        let mut r = robot(model.clone(), rho);
        r.start(&cmd, dt).unwrap();
        let x_eq = r.free_state().x;
        r.set_free_state(x_eq + top * (1e-5 / top.amax()), FreeVector::zeros())
            .unwrap();
        let e0 = modal_energy(&r, &x_eq);
        for _ in 0..4 {
            r.step(&cmd, &Wrench::default()).unwrap();
        }
        remaining.push(modal_energy(&r, &x_eq) / e0);
    }
    println!("top-mode energy fraction after 4 steps for rho = 1, .8, .5, .2, 0: {remaining:?}");
    assert!(
        (remaining[0] - 1.0).abs() < 1e-2,
        "rho = 1 must not dissipate: {}",
        remaining[0]
    );
    for k in 1..remaining.len() {
        assert!(
            remaining[k] < remaining[k - 1],
            "not monotonic: {remaining:?}"
        );
    }
    assert!(
        remaining[4] < 1e-3,
        "rho = 0 should annihilate the high mode: {}",
        remaining[4]
    );
}

/// Smooth straight move along world x from `p0`: L in T seconds, s(t) = L (t/T − sin(2πt/T)/(2π)).
fn line_command(p0: Isometry3<f64>, l: f64, tt: f64) -> impl Fn(f64) -> TcpCommand {
    move |t: f64| {
        let tau = std::f64::consts::TAU;
        let (s, v, a) = if t < tt {
            (
                l * (t / tt - (tau * t / tt).sin() / tau),
                l / tt * (1.0 - (tau * t / tt).cos()),
                l / tt * tau / tt * (tau * t / tt).sin(),
            )
        } else {
            (l, 0.0, 0.0)
        };
        let mut pose = p0;
        pose.translation.vector += Vector3::new(s, 0.0, 0.0);
        TcpCommand {
            pose,
            linear_velocity: Vector3::new(v, 0.0, 0.0),
            angular_velocity: Vector3::zeros(),
            linear_acceleration: Vector3::new(a, 0.0, 0.0),
            angular_acceleration: Vector3::zeros(),
        }
    }
}

#[test]
fn stiff_limit_tracks_setpoints_within_a_micrometre() {
    let model = FlexibleModel::tx200_default()
        .unwrap()
        .with_stiffness_scaled(1e4);
    let q = case_q();
    let p0 = rigid_pose(&model, &q);
    let dt = 1e-4;
    let cmd_at = line_command(p0, 0.02, 0.4);
    let mut r = robot(model, 0.8);
    let s0 = r.start(&cmd_at(0.0), dt).unwrap();
    let mut worst = (s0.pose.translation.vector - p0.translation.vector).norm();
    let n = (0.5 / dt) as usize;
    for k in 1..=n {
        let c = cmd_at(k as f64 * dt);
        let s = r.step(&c, &Wrench::default()).unwrap();
        worst = worst.max((s.pose.translation.vector - c.pose.translation.vector).norm());
    }
    println!("worst tracking error {worst:e} m");
    assert!(worst < 1e-6, "tracking error {worst} m");
}

#[test]
fn moving_tcp_velocity_matches_finite_differences_of_pose() {
    let model = FlexibleModel::tx200_default().unwrap();
    let p0 = rigid_pose(&model, &case_q());
    let dt = 1e-4;
    let cmd_at = line_command(p0, 0.02, 0.4);
    let mut r = robot(model, 0.8);
    let mut samples = vec![r.start(&cmd_at(0.0), dt).unwrap()];
    let mut max_its = 0;
    let w = Wrench {
        force: Vector3::new(-60.0, 140.0, -30.0),
        moment: Vector3::zeros(),
    };
    for k in 1..=3000 {
        // Milling-like wrench ramped in over 0.1 s (a step would ring the kHz modes, which the
        // central difference of the poses cannot resolve at this dt).
        let f = (k as f64 * dt / 0.1).min(1.0);
        let wk = Wrench {
            force: w.force * f,
            moment: w.moment * f,
        };
        samples.push(r.step(&cmd_at(k as f64 * dt), &wk).unwrap());
        max_its = max_its.max(r.stats().newton_iterations);
    }
    let mut worst: f64 = 0.0;
    let mut vmax: f64 = 0.0;
    for k in 1..samples.len() - 1 {
        let fd = (samples[k + 1].pose.translation.vector - samples[k - 1].pose.translation.vector)
            / (2.0 * dt);
        worst = worst.max((fd - samples[k].linear_velocity).norm());
        vmax = vmax.max(samples[k].linear_velocity.norm());
    }
    println!(
        "max Newton iterations {max_its}, velocity mismatch {worst:e} m/s (max speed {vmax} m/s)"
    );
    assert!(max_its <= 4, "Newton iterations {max_its}");
    assert!(worst < 1e-3 * vmax, "velocity mismatch {worst}");
}
