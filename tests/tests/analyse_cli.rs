//! Pins `robot-proc analyse` at a TCP pose and under a TCP moment (issue 3): `--tcp-mm` at the undeformed TCP of
//! the reference configuration reproduces the default analysis; `--tcp-rpy-deg` reaches the requested pose
//! (checked by the analytic FK of the job's TX200, an independent chain); bad combinations and unreachable poses
//! exit 2 naming them; `--moment-nm` enters the deflection as C·[F; M] and the full nonlinear static solution
//! agrees with it; the human table carries the TCP orientation and the full 6×6 stiffness of the JSON.

use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

use anyhow::{anyhow, ensure, Result};
use cosim_tests::{bin, code, job, spawn, stderr, wait_limit};
use nalgebra::{
    Isometry3, Matrix3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6,
};

const LIMIT: Duration = Duration::from_secs(60);

/// Run a workspace binary with arguments under the watchdog.
fn run(name: &str, args: &[&dyn AsRef<OsStr>]) -> Result<Output> {
    let mut cmd = Command::new(bin(name)?);
    for a in args {
        cmd.arg(a);
    }
    Ok(wait_limit(spawn(&mut cmd)?, LIMIT)?.0)
}

fn short_job() -> PathBuf {
    job("tests/jobs/short.toml")
}

/// `robot-proc analyse --job short.toml <extra>`.
fn analyse(extra: &[&str]) -> Result<Output> {
    let j = short_job();
    let mut args: Vec<&dyn AsRef<OsStr>> = vec![&"analyse", &"--job", &j];
    for e in extra {
        args.push(e);
    }
    run("robot-proc", &args)
}

/// `robot-proc analyse --json` of the short job, parsed (exit 0 required).
fn analyse_json(extra: &[&str]) -> Result<serde_json::Value> {
    let mut args = vec!["--json"];
    args.extend_from_slice(extra);
    let o = analyse(&args)?;
    ensure!(
        code(&o) == Some(0),
        "analyse {extra:?} exited {:?}: {}",
        code(&o),
        stderr(&o)
    );
    Ok(serde_json::from_slice(&o.stdout)?)
}

fn f64_at(v: &serde_json::Value, ptr: &str) -> Result<f64> {
    v.pointer(ptr)
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| anyhow!("no number at {ptr}"))
}

fn vec_at<const N: usize>(v: &serde_json::Value, ptr: &str) -> Result<[f64; N]> {
    let mut a = [0.0; N];
    for (i, x) in a.iter_mut().enumerate() {
        *x = f64_at(v, &format!("{ptr}/{i}"))?;
    }
    Ok(a)
}

fn mat6_at(v: &serde_json::Value, ptr: &str) -> Result<Matrix6<f64>> {
    let mut m = Matrix6::zeros();
    for r in 0..6 {
        for c in 0..6 {
            m[(r, c)] = f64_at(v, &format!("{ptr}/{r}/{c}"))?;
        }
    }
    Ok(m)
}

/// "a,b,c" with round-trip precision.
fn list(v: &[f64]) -> String {
    v.iter().map(f64::to_string).collect::<Vec<_>>().join(",")
}

/// Undeformed TCP position of an analysis, in mm.
fn rigid_tcp_mm(a: &serde_json::Value) -> Result<[f64; 3]> {
    Ok(vec_at::<3>(a, "/rigid_tcp_position_m")?.map(|v| v * 1e3))
}

/// Roll, pitch, yaw (deg) with R = Rz(yaw)·Ry(pitch)·Rx(roll).
fn rpy_deg(r: &UnitQuaternion<f64>) -> [f64; 3] {
    let (a, b, c) = r.euler_angles();
    [a, b, c].map(f64::to_degrees)
}

/// The job's TX200 by the analytic kinematics (robot_proc::kinematics), not the flexible model's chain.
fn analytic_fk(joint_deg: &[f64; 6]) -> Result<Isometry3<f64>> {
    let (j, _) = job::Job::load(&short_job())?;
    let kin = robot_proc::setup::kinematics_from_job(&j);
    Ok(kin.fk(&joint_deg.map(f64::to_radians)))
}

#[test]
fn tcp_pose_of_the_reference_reproduces_the_default() -> Result<()> {
    let a = analyse_json(&[])?;
    let p = rigid_tcp_mm(&a)?;
    let b = analyse_json(&["--tcp-mm", &list(&p)])?;
    let (qa, qb) = (
        vec_at::<6>(&a, "/joint_deg")?,
        vec_at::<6>(&b, "/joint_deg")?,
    );
    for i in 0..6 {
        ensure!(
            (qa[i] - qb[i]).abs() <= 1e-6 * qa[i].abs().max(1.0),
            "joint {}: default {} vs --tcp-mm {} deg",
            i + 1,
            qa[i],
            qb[i]
        );
    }
    for key in ["/stiffness", "/compliance"] {
        let (ka, kb) = (mat6_at(&a, key)?, mat6_at(&b, key)?);
        let rel = (ka - kb).amax() / ka.amax();
        println!("{key}: max |Δ| / max |entry| = {rel:e}");
        ensure!(rel <= 1e-6, "{key} differs by {rel:e} (relative)");
    }
    let (fa, fb) = (
        f64_at(&a, "/modes/0/frequency_hz")?,
        f64_at(&b, "/modes/0/frequency_hz")?,
    );
    ensure!((fa - fb).abs() <= 1e-6 * fa, "first mode {fa} vs {fb} Hz");
    // The default orientation is the undeformed chain's at the reference configuration: giving that
    // orientation explicitly (from the independent analytic FK) changes nothing.
    let r0 = analytic_fk(&qa)?.rotation;
    let c = analyse_json(&["--tcp-mm", &list(&p), "--tcp-rpy-deg", &list(&rpy_deg(&r0))])?;
    let qc = vec_at::<6>(&c, "/joint_deg")?;
    for i in 0..6 {
        ensure!(
            (qa[i] - qc[i]).abs() <= 1e-6 * qa[i].abs().max(1.0),
            "joint {}: default {} vs explicit default rpy {} deg",
            i + 1,
            qa[i],
            qc[i]
        );
    }
    Ok(())
}

#[test]
fn tcp_orientation_moves_the_joints_to_the_requested_pose() -> Result<()> {
    let a = analyse_json(&[])?;
    let qa = vec_at::<6>(&a, "/joint_deg")?;
    let p = rigid_tcp_mm(&a)?;
    // Tilt the tool 10° about world y, then turn it 20° about its own axis.
    let r0 = analytic_fk(&qa)?.rotation;
    let r1 = UnitQuaternion::from_euler_angles(0.0, 10f64.to_radians(), 0.0)
        * r0
        * UnitQuaternion::from_euler_angles(0.0, 0.0, 20f64.to_radians());
    let rpy = rpy_deg(&r1);
    let b = analyse_json(&["--tcp-mm", &list(&p), "--tcp-rpy-deg", &list(&rpy)])?;
    let qb = vec_at::<6>(&b, "/joint_deg")?;
    let moved = (0..6).map(|i| (qa[i] - qb[i]).abs()).fold(0.0, f64::max);
    println!("rpy {rpy:?} deg: joints {qb:?} deg, largest change {moved:.3} deg");
    ensure!(moved > 5.0, "joints barely moved: {qa:?} → {qb:?}");
    // Independent check: the analytic FK at the reported joints gives the requested pose.
    let got = analytic_fk(&qb)?;
    let want = Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), r1);
    let dp = (got.translation.vector * 1e3 - want.translation.vector).norm();
    let dr = got.rotation.angle_to(&r1);
    println!("FK vs request: {dp:e} mm, {dr:e} rad");
    ensure!(dp < 1e-6, "position off by {dp} mm");
    ensure!(dr < 1e-8, "orientation off by {dr} rad");
    // The reported undeformed TCP is the requested position too.
    let pb = rigid_tcp_mm(&b)?;
    let e = (Vector3::from(pb) - Vector3::from(p)).norm();
    ensure!(e < 1e-6, "rigid TCP {pb:?} vs requested {p:?} mm");
    Ok(())
}

#[test]
fn bad_pose_arguments_exit_2_naming_them() -> Result<()> {
    // --q-deg and --tcp-mm are exclusive.
    let o = analyse(&["--q-deg", "0,45,90,0,45,0", "--tcp-mm", "1487,0,304"])?;
    ensure!(code(&o) == Some(2), "exit {:?}: {}", code(&o), stderr(&o));
    ensure!(stderr(&o).contains("--tcp-mm"), "{}", stderr(&o));
    // --tcp-rpy-deg needs --tcp-mm.
    let o = analyse(&["--tcp-rpy-deg", "180,0,180"])?;
    ensure!(code(&o) == Some(2), "exit {:?}: {}", code(&o), stderr(&o));
    // Wrong count.
    let o = analyse(&["--tcp-mm", "1487,0"])?;
    ensure!(code(&o) == Some(2), "exit {:?}: {}", code(&o), stderr(&o));
    ensure!(stderr(&o).contains("--tcp-mm needs 3"), "{}", stderr(&o));
    // A pose 4 m from the base: unreachable, named in mm.
    let o = analyse(&["--tcp-mm", "4000,0,300"])?;
    let err = stderr(&o);
    println!("{err}");
    ensure!(code(&o) == Some(2), "exit {:?}: {err}", code(&o));
    ensure!(err.contains("unreachable"), "{err}");
    ensure!(
        err.contains("4000,0,300") && err.contains("(4000.000, 0.000, 300.000) mm"),
        "{err}"
    );
    // Non-finite moment, named with its values.
    let o = analyse(&["--force-n", "0,200,0", "--moment-nm", "1,nan,0"])?;
    let err = stderr(&o);
    ensure!(code(&o) == Some(2), "exit {:?}: {err}", code(&o));
    ensure!(err.contains("--moment-nm") && err.contains("NaN"), "{err}");
    let o = analyse(&["--moment-nm", "1,2"])?;
    ensure!(code(&o) == Some(2), "exit {:?}: {}", code(&o), stderr(&o));
    Ok(())
}

/// The deflection (translation; rotation) of an analysis run.
fn deflection(a: &serde_json::Value) -> Result<Vector6<f64>> {
    let t = vec_at::<3>(a, "/deflection/translation_m")?;
    let r = vec_at::<3>(a, "/deflection/rotation_rad")?;
    Ok(Vector6::new(t[0], t[1], t[2], r[0], r[1], r[2]))
}

#[test]
fn moment_enters_the_deflection_through_the_compliance() -> Result<()> {
    let (f, m) = ([0.0, 200.0, 0.0], [5.0, -8.0, 10.0]);
    let a = analyse_json(&["--force-n", &list(&f), "--moment-nm", &list(&m)])?;
    let b = analyse_json(&["--force-n", &list(&f)])?;
    let c = mat6_at(&a, "/compliance")?;
    ensure!(
        vec_at::<3>(&a, "/deflection/moment_nm")? == m,
        "moment not reported"
    );
    let w = Vector6::new(f[0], f[1], f[2], m[0], m[1], m[2]);
    let (da, db) = (deflection(&a)?, deflection(&b)?);
    let expected = c * w;
    let err = (da - expected).amax() / expected.amax();
    println!(
        "deflection {:?} (µm, µrad), C·[F; M] {:?}, relative error {err:e}",
        (da * 1e6).as_slice(),
        (expected * 1e6).as_slice()
    );
    ensure!(err < 1e-9, "deflection off C·[F; M] by {err:e}");
    // The moment's own share: C·[0; M], visible in the rotation (C_rr·M is tens of µrad here).
    let dm = da - db;
    let cm = c.fixed_view::<6, 3>(0, 3) * Vector3::from(m);
    let rot = dm.fixed_rows::<3>(3).norm();
    ensure!(rot > 1e-5, "moment barely rotates the TCP: {rot:e} rad");
    ensure!(
        (dm - cm).amax() < 1e-9 * cm.amax(),
        "moment share {dm:?} vs C·[0; M] {cm:?}"
    );
    // Independent path: the full nonlinear static solution under a pure moment displaces the TCP by C_tm·M.
    let big = [50.0, -80.0, 100.0];
    let e = analyse_json(&["--moment-nm", &list(&big)])?;
    let nl = Vector3::from(vec_at::<3>(&e, "/deflection/nonlinear_translation_m")?);
    let lin = c.fixed_view::<3, 3>(0, 3) * Vector3::from(big);
    let rel = (nl - lin).norm() / lin.norm();
    println!(
        "pure moment {big:?} N·m: nonlinear {:?} µm, C_tm·M {:?} µm, relative {rel:.2e}",
        (nl * 1e6).as_slice(),
        (lin * 1e6).as_slice()
    );
    ensure!(lin.norm() > 1e-5, "C_tm·M too small to test: {lin:?}");
    ensure!(rel < 0.01, "nonlinear vs linear under a moment: {rel:e}");
    Ok(())
}

#[test]
fn table_shows_orientation_and_full_stiffness() -> Result<()> {
    let a = analyse_json(&[])?;
    let o = analyse(&[])?;
    ensure!(code(&o) == Some(0), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    // TCP orientation (rpy) of the gravity equilibrium, against the JSON rotation matrix.
    let line = table
        .lines()
        .find(|l| l.starts_with("TCP (mm)"))
        .ok_or_else(|| anyhow!("no TCP line: {table}"))?;
    let rpy = numbers_after(line, "rpy (deg)")?;
    ensure!(rpy.len() == 3, "{line}");
    let d = rpy.iter().map(|v| v.to_radians()).collect::<Vec<_>>();
    let printed = UnitQuaternion::from_euler_angles(d[0], d[1], d[2]);
    let mut r = Matrix3::zeros();
    for i in 0..3 {
        for k in 0..3 {
            r[(i, k)] = f64_at(&a, &format!("/tcp_rotation/{i}/{k}"))?;
        }
    }
    let json = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
    let ang = printed.angle_to(&json);
    ensure!(
        ang < 1e-5,
        "printed rpy {rpy:?} is {ang:e} rad off the JSON rotation"
    );
    // The full 6×6 stiffness, SI, with its units stated.
    let (i, head) = table
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with("stiffness K"))
        .ok_or_else(|| anyhow!("no stiffness block: {table}"))?;
    ensure!(head.contains("N/m") && head.contains("N·m/rad"), "{head}");
    let k = mat6_at(&a, "/stiffness")?;
    for (r, l) in table.lines().skip(i + 1).take(6).enumerate() {
        let row: Vec<f64> = l
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()?;
        ensure!(row.len() == 6, "stiffness row {r}: {l}");
        for (c, v) in row.iter().enumerate() {
            ensure!(
                (v - k[(r, c)]).abs() <= 1e-4 * k[(r, c)].abs(),
                "K[{r}][{c}]: table {v} vs JSON {}",
                k[(r, c)]
            );
        }
    }
    Ok(())
}

/// The numbers inside the first parenthesis after `tag` in `line`.
fn numbers_after(line: &str, tag: &str) -> Result<Vec<f64>> {
    let rest = line
        .split_once(tag)
        .map(|(_, r)| r)
        .ok_or_else(|| anyhow!("no {tag:?} in {line}"))?;
    let inside = rest
        .split_once('(')
        .and_then(|(_, r)| r.split_once(')'))
        .map(|(s, _)| s)
        .ok_or_else(|| anyhow!("no (…) after {tag:?} in {line}"))?;
    Ok(inside
        .split(',')
        .map(|s| s.trim().parse())
        .collect::<Result<_, _>>()?)
}
