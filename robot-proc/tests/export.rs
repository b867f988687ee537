//! `robot-proc export` pins down: the VAL3 program of the paper case's (synthetically corrected) trajectory
//! parses with a reader of its own, its points stay within the stated tolerance of every setpoint (max
//! distance to the decimated polyline), their frame, Rx-Ry-Rz angles and configuration flags agree with the FK
//! of the IK solution, and the joint CSV round-trips (FK of its joints = the setpoint poses within 1e-9 m);
//! bad inputs are located (file:line) with exit 2. The RAPID module alike: a reader of its own (numbers read
//! in single precision, as the controller stores them), points within the tolerance, FK through the work object,
//! confdata from the joint solution, cfx = the geometric branch of every IK solution.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use ipc_types::csv::SETPOINT_COLUMNS;
use job::{pose_to_wire, Job};
use nalgebra::{Isometry3, Translation3, Vector3};
use robot_proc::export::{configuration, from_rxryrz, point_segment};
use robot_proc::kinematics::wrap_angle;
use robot_proc::setup::kinematics_from_job;

fn paper_job() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../optimiser-proc/jobs/paper-case.toml")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("robot-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The job's nominal setpoints with a smooth correction (±30 µm across, ±10 µm in z, period 20 mm of s) as
/// an optimiser's setpoint CSV; gives the file and the commanded poses.
fn corrected_setpoints(dir: &Path) -> (PathBuf, Vec<Isometry3<f64>>) {
    let (job, src) = Job::load(&paper_job()).unwrap();
    let traj = job.trajectory(&src).unwrap();
    let mut text = format!("{SETPOINT_COLUMNS}\n");
    let mut poses = Vec::new();
    for (i, sp) in trajectory::setpoints(&traj.path, &traj.profile, job.dt())
        .unwrap()
        .enumerate()
    {
        let w = std::f64::consts::TAU * sp.s / 0.02;
        let d = Vector3::new(0.0, 30e-6 * w.sin(), 10e-6 * w.cos());
        let pose = Translation3::from(d) * sp.pose;
        let (p, q) = pose_to_wire(&pose);
        let mut row = vec![sp.t, sp.s, sp.s_dot];
        row.extend(p);
        row.extend(q);
        row.extend([0.0; 12]);
        row.extend([0.0, 0.0, 0.0]);
        let row: Vec<String> = row.iter().map(f64::to_string).collect();
        text.push_str(&format!("{i},{}\n", row.join(",")));
        poses.push(pose);
    }
    let f = dir.join("corrected_setpoints.csv");
    std::fs::write(&f, text).unwrap();
    (f, poses)
}

fn export(sp: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_robot-proc"))
        .arg("export")
        .arg("--job")
        .arg(paper_job())
        .arg("--setpoints")
        .arg(sp)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// What the reader finds in a `corrected.val3`.
#[derive(Default)]
struct Val3 {
    frame: Option<[f64; 6]>,
    tool: Option<[f64; 6]>,
    /// mdesc name → (field, value) pairs.
    mdesc: Vec<(String, Vec<(String, String)>)>,
    points: Vec<([f64; 6], [String; 3], usize)>,
    /// movel calls: (point index, mdesc name).
    moves: Vec<(usize, String)>,
}

fn braces(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = s;
    while let Some(a) = rest.find('{') {
        let b = rest[a..].find('}').expect("unclosed brace") + a;
        out.push(&rest[a + 1..b]);
        rest = &rest[b + 1..];
    }
    out
}

fn six(s: &str) -> [f64; 6] {
    let v: Vec<f64> = s.split(',').map(|x| x.trim().parse().unwrap()).collect();
    v.try_into().expect("six numbers")
}

/// A small reader of the readable VAL3 form: data lines, then `begin` … `end`.
fn read_val3(text: &str) -> Val3 {
    let mut v = Val3::default();
    let mut in_prog = false;
    for l in text.lines() {
        let code = l.split("//").next().unwrap().trim();
        if code.is_empty() {
            continue;
        }
        if code == "begin" {
            in_prog = true;
            continue;
        }
        if code == "end" {
            in_prog = false;
            continue;
        }
        if in_prog {
            if let Some(args) = code.strip_prefix("movel(") {
                let args: Vec<&str> = args
                    .trim_end_matches(')')
                    .split(',')
                    .map(str::trim)
                    .collect();
                assert_eq!(args.len(), 3, "{code}");
                assert_eq!(args[1], "tTool");
                let k = args[0]
                    .strip_prefix("pPoint[")
                    .unwrap()
                    .trim_end_matches(']');
                v.moves.push((k.parse().unwrap(), args[2].to_string()));
            } else {
                assert!(
                    code.starts_with("movej(") || code == "waitEndMove()",
                    "{code}"
                );
            }
            continue;
        }
        let (decl, value) = code.split_once(" = ").expect("declaration");
        let (ty, name) = decl.split_once(' ').unwrap();
        let b = braces(value);
        match ty {
            "frame" => v.frame = Some(six(b[0])),
            "tool" => v.tool = Some(six(b[0])),
            "joint" => assert_eq!(b[0].split(',').count(), 6),
            "mdesc" => v.mdesc.push((
                name.to_string(),
                b[0].split(',')
                    .map(|f| {
                        let (k, x) = f.trim().split_once(' ').unwrap();
                        (k.to_string(), x.to_string())
                    })
                    .collect(),
            )),
            "pointRx" => {
                let k: usize = name
                    .strip_prefix("pPoint[")
                    .unwrap()
                    .trim_end_matches(']')
                    .parse()
                    .unwrap();
                assert_eq!(k, v.points.len(), "points in order");
                let c: Vec<String> = b[1].split(',').map(|x| x.trim().to_string()).collect();
                let line: usize = l
                    .rsplit("setpoint line ")
                    .next()
                    .unwrap()
                    .trim()
                    .parse()
                    .unwrap();
                v.points.push((six(b[0]), c.try_into().unwrap(), line));
            }
            _ => panic!("unknown declaration {code}"),
        }
    }
    v
}

fn trsf_iso(t: &[f64; 6]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0] * 1e-3, t[1] * 1e-3, t[2] * 1e-3),
        from_rxryrz([t[3], t[4], t[5]].map(f64::to_radians)),
    )
}

/// Largest distance (m) from a setpoint to the polyline through the points `pts` kept at the steps `kept`, each
/// setpoint measured against the segment of the kept pair around it.
fn polyline_worst(poses: &[Isometry3<f64>], kept: &[usize], pts: &[Vector3<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (k, w) in kept.windows(2).enumerate() {
        for pose in &poses[w[0]..=w[1]] {
            worst = worst.max(point_segment(&pose.translation.vector, &pts[k], &pts[k + 1]).0);
        }
    }
    worst
}

#[test]
fn paper_case_val3_within_tolerance_and_joint_csv_round_trips() {
    let dir = tmp("paper");
    let (sp, poses) = corrected_setpoints(&dir);
    let out = dir.join("robot");
    let o = export(&sp, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (job, _) = Job::load(&paper_job()).unwrap();
    let kin = kinematics_from_job(&job);

    // Joint CSV: FK of every row = the setpoint pose; flags = the configuration of the joints.
    let jtext = std::fs::read_to_string(out.join("joints.csv")).unwrap();
    let mut lines = jtext.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,shoulder,elbow,wrist"
    );
    let mut joints = Vec::new();
    for (l, pose) in lines.zip(&poses) {
        let f: Vec<&str> = l.split(',').collect();
        let q: [f64; 6] = std::array::from_fn(|k| f[k + 1].parse::<f64>().unwrap().to_radians());
        let fk = kin.fk(&q);
        assert!(
            (fk.translation.vector - pose.translation.vector).norm() < 1e-9,
            "{l}"
        );
        assert!(fk.rotation.angle_to(&pose.rotation) < 1e-9, "{l}");
        let c = configuration(&kin, &q);
        assert_eq!(
            [f[7], f[8], f[9]],
            [c.shoulder.as_str(), c.elbow.as_str(), c.wrist.as_str()]
        );
        joints.push(q);
    }
    assert_eq!(joints.len(), poses.len());
    // The reference posture (q3 = 90°, q5 = 45°, wrist in front of axis 1).
    assert!(jtext
        .lines()
        .nth(1)
        .unwrap()
        .ends_with("righty,epositive,wpositive"));

    let v = read_val3(&std::fs::read_to_string(out.join("corrected.val3")).unwrap());
    let n = v.points.len();
    assert!(n > 2 && n < poses.len() / 10, "{n} points");
    // Moves: every point after the first, in order, each with a declared mdesc blending within tolerance.
    assert_eq!(
        v.moves.iter().map(|m| m.0).collect::<Vec<_>>(),
        (1..n).collect::<Vec<_>>()
    );
    let names: HashSet<&str> = v.mdesc.iter().map(|m| m.0.as_str()).collect();
    for (_, m) in &v.moves {
        assert!(names.contains(m.as_str()), "{m}");
    }
    for (name, fields) in v.mdesc.iter().filter(|m| m.0.starts_with("mDesc")) {
        let get = |k: &str| fields.iter().find(|f| f.0 == k).unwrap().1.clone();
        assert_eq!(get("blend"), "cartesian", "{name}");
        let leave: f64 = get("leave").parse().unwrap();
        let reach: f64 = get("reach").parse().unwrap();
        assert!(leave + reach <= 5e-3 + 1e-12 && leave > 0.0);
        let tvel: f64 = get("tvel").parse().unwrap();
        assert!(tvel > 0.0 && tvel <= job.feed_rate() * 1e3 + 0.1, "{tvel}");
    }
    // Tool = robot.tool_offset_mm; frame = the job's world in the robot's world (MDH frame 0).
    assert_eq!(
        v.tool.unwrap().map(|x| x + 0.0),
        [0.0, 0.0, 250.0, 0.0, 0.0, 0.0]
    );
    let f_job = trsf_iso(&v.frame.unwrap());
    let robot_world = kin.world_from_frame0().inverse();
    assert!((f_job.translation.vector - robot_world.translation.vector).norm() < 1e-9);

    // Points: pose in fJob = FK of the IK solution at their setpoint; flags = its configuration.
    let mut kept = Vec::new();
    for (t, c, line) in &v.points {
        let i = line - 2;
        kept.push(i);
        let fk = kin.fk(&joints[i]);
        let p = trsf_iso(t);
        assert!(
            (p.translation.vector - fk.translation.vector).norm() < 2e-9,
            "line {line}"
        );
        assert!(p.rotation.angle_to(&fk.rotation) < 1e-8, "line {line}");
        // In the robot's world frame through fJob.
        let in_robot = f_job * p;
        assert!(
            (in_robot.translation.vector - (robot_world * fk).translation.vector).norm() < 1e-8
        );
        let cf = configuration(&kin, &joints[i]);
        assert_eq!(
            [c[0].as_str(), c[1].as_str(), c[2].as_str()],
            [cf.shoulder.as_str(), cf.elbow.as_str(), cf.wrist.as_str()]
        );
    }
    assert_eq!(kept[0], 0);
    assert_eq!(*kept.last().unwrap(), poses.len() - 1);
    // Every setpoint within the tolerance of the polyline through the points (as written, in mm).
    let pts: Vec<Vector3<f64>> = v
        .points
        .iter()
        .map(|p| trsf_iso(&p.0).translation.vector)
        .collect();
    let worst = polyline_worst(&poses, &kept, &pts);
    assert!(worst <= 2.5e-6 + 1e-9, "decimation deviation {worst:e} m");
    println!(
        "paper case: {} setpoints → {n} points, max deviation {:.3} µm",
        poses.len(),
        worst * 1e6
    );

    // A tighter tolerance keeps more points, still within it.
    let o = export(&sp, &dir.join("tight"), &["--tolerance-um", "1"]);
    assert!(o.status.success());
    let t = read_val3(&std::fs::read_to_string(dir.join("tight/corrected.val3")).unwrap());
    assert!(t.points.len() > n);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn configuration_flags_tell_the_ik_branches_apart() {
    // Two IK solutions have the same flags exactly when they are the same arm/wrist branch (same q1, q2, q3,
    // q5; q4, q6 may differ by 2π), and the eight flag combinations all occur.
    let (job, _) = Job::load(&paper_job()).unwrap();
    let kin = kinematics_from_job(&job);
    let mut seen = HashSet::new();
    for q in [
        [0.3, 0.5, 1.2, 0.4, 0.7, 0.2],
        [0.0, -0.2, 2.3, 0.1, -0.5, 0.0],
        [-1.0, 0.1, 1.9, -0.3, 0.4, 1.0],
    ] {
        let sols = kin.ik_all(&kin.fk(&q)).unwrap();
        for a in &sols {
            for b in &sols {
                let same = [0, 1, 2, 4]
                    .iter()
                    .all(|&k| wrap_angle(a[k] - b[k]).abs() < 1e-9);
                assert_eq!(
                    same,
                    configuration(&kin, a) == configuration(&kin, b),
                    "{a:?} {b:?}"
                );
            }
            seen.insert(configuration(&kin, a).to_string());
        }
    }
    assert_eq!(seen.len(), 8, "{seen:?}");
}

#[test]
fn bad_inputs_are_located_with_exit_2() {
    let dir = tmp("bad");
    let (sp, _) = corrected_setpoints(&dir);
    let text = std::fs::read_to_string(&sp).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // A malformed value on line 5.
    let mut bad = lines.clone();
    bad[4] = bad[4].replacen(',', ",x", 2);
    let f = dir.join("malformed.csv");
    std::fs::write(&f, bad.join("\n")).unwrap();
    let o = export(&f, &dir.join("o1"), &[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("malformed.csv:5"), "{e}");
    // An unreachable setpoint on line 100 (5 m away).
    let mut f2: Vec<String> = lines[99].split(',').map(String::from).collect();
    f2[4] = "5.0".into();
    lines[99] = f2.join(",");
    let f = dir.join("far.csv");
    std::fs::write(&f, lines.join("\n")).unwrap();
    let o = export(&f, &dir.join("o2"), &[]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("far.csv:100") && e.contains("reference_configuration_deg"),
        "{e}"
    );
    // A bad tolerance.
    let o = export(&sp, &dir.join("o3"), &["--tolerance-um", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tolerance-um"));
    // A failed export leaves no robot file behind.
    for o in ["o1", "o2", "o3"] {
        for f in [
            "joints.csv",
            "joints.csv.partial",
            "corrected.val3",
            "corrected.mod",
        ] {
            assert!(!dir.join(o).join(f).exists(), "{o}/{f}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the reader finds in a `corrected.mod`: the data declarations by type and name (their bracketed value
/// as nested lists of numbers and words), and the moves of `main()`.
#[derive(Default)]
struct Rapid {
    data: Vec<(String, String, Value)>,
    /// MoveL: (target, speed, zone, tool, work object).
    moves: Vec<[String; 5]>,
    /// Comment after each robtarget: its setpoint line.
    lines: Vec<usize>,
    abs_j: usize,
}

/// A RAPID aggregate: a number (as the controller stores a `num`: single precision), a word or a list.
#[derive(Debug, Clone)]
enum Value {
    Num(f64),
    Word(String),
    List(Vec<Value>),
}

impl Value {
    fn list(&self) -> &[Value] {
        match self {
            Value::List(v) => v,
            other => panic!("not a list: {other:?}"),
        }
    }
    fn num(&self) -> f64 {
        match self {
            Value::Num(x) => *x,
            other => panic!("not a number: {other:?}"),
        }
    }
    fn nums(&self) -> Vec<f64> {
        self.list().iter().map(Value::num).collect()
    }
    fn list_word(self) -> String {
        match self {
            Value::Word(w) => w,
            other => panic!("not a word: {other:?}"),
        }
    }
}

/// Parse one aggregate `[a, [b, c], "s", TRUE]`.
fn aggregate(s: &str) -> Value {
    fn parse(t: &[u8], i: &mut usize) -> Value {
        while t[*i] == b' ' {
            *i += 1;
        }
        if t[*i] == b'[' {
            *i += 1;
            let mut v = Vec::new();
            loop {
                v.push(parse(t, i));
                while t[*i] == b' ' {
                    *i += 1;
                }
                match t[*i] {
                    b',' => *i += 1,
                    b']' => {
                        *i += 1;
                        return Value::List(v);
                    }
                    c => panic!("unexpected {:?} at {}", c as char, *i),
                }
            }
        }
        let start = *i;
        while *i < t.len() && !matches!(t[*i], b',' | b']') {
            *i += 1;
        }
        let w = std::str::from_utf8(&t[start..*i]).unwrap().trim();
        match w.parse::<f32>() {
            Ok(x) => Value::Num(x as f64),
            Err(_) => Value::Word(w.to_string()),
        }
    }
    let mut i = 0;
    let v = parse(s.as_bytes(), &mut i);
    assert_eq!(s[i..].trim(), "", "trailing text after the aggregate: {s}");
    v
}

/// A small reader of the RAPID module as written: `MODULE`, `!` comments, `PERS`/`CONST` declarations, `PROC
/// main()` with `ConfL`, `SingArea`, `MoveAbsJ`, `MoveL`, `ENDPROC`, `ENDMODULE`.
fn read_rapid(text: &str) -> Rapid {
    let mut r = Rapid::default();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("MODULE Corrected"));
    let (mut in_proc, mut ended) = (false, false);
    for l in lines {
        let (code, comment) = l.split_once('!').unwrap_or((l, ""));
        let code = code.trim();
        if code.is_empty() {
            continue;
        }
        assert!(!ended, "text after ENDMODULE: {l}");
        match code {
            "PROC main()" => in_proc = true,
            "ENDPROC" => in_proc = false,
            "ENDMODULE" => ended = true,
            _ if in_proc => {
                let c = code.strip_suffix(';').expect("statement ends with ;");
                if let Some(args) = c.strip_prefix("MoveL ") {
                    let a: Vec<String> = args.split(',').map(|x| x.trim().to_string()).collect();
                    assert_eq!(a.len(), 4, "{c}");
                    let (tool, wobj) = a[3].split_once(" \\WObj:=").expect("\\WObj");
                    r.moves.push([
                        a[0].clone(),
                        a[1].clone(),
                        a[2].clone(),
                        tool.into(),
                        wobj.into(),
                    ]);
                } else if c.starts_with("MoveAbsJ jStart \\NoEOffs, vApproach, fine, tTool") {
                    r.abs_j += 1;
                } else {
                    assert!(c == "ConfL \\On" || c == "SingArea \\Off", "{c}");
                }
            }
            _ => {
                let c = code.strip_suffix(';').expect("declaration ends with ;");
                let (decl, value) = c.split_once(" := ").expect("declaration");
                let mut w = decl.split_whitespace();
                let (kind, ty, name) = (w.next().unwrap(), w.next().unwrap(), w.next().unwrap());
                assert!(kind == "PERS" || kind == "CONST", "{decl}");
                if ty == "robtarget" {
                    let line = comment.rsplit("setpoint line ").next().unwrap().trim();
                    r.lines.push(line.parse().unwrap());
                }
                r.data.push((ty.into(), name.into(), aggregate(value)));
            }
        }
    }
    assert!(ended, "ENDMODULE");
    r
}

fn rapid_pose(v: &Value) -> Isometry3<f64> {
    let (t, q) = (v.list()[0].nums(), v.list()[1].nums());
    let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    assert!((quat.norm() - 1.0).abs() < 1e-6, "unit quaternion {q:?}");
    assert!(q[0] >= 0.0, "q1 ≥ 0: {q:?}");
    Isometry3::from_parts(
        Translation3::new(t[0] * 1e-3, t[1] * 1e-3, t[2] * 1e-3),
        nalgebra::UnitQuaternion::from_quaternion(quat),
    )
}

#[test]
fn paper_case_rapid_within_tolerance_with_the_fk_of_its_configuration() {
    let dir = tmp("rapid");
    let (sp, poses) = corrected_setpoints(&dir);
    let out = dir.join("robot");
    let o = export(&sp, &out, &["--language", "rapid"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("corrected.val3").exists(), "--language rapid");
    let (job, _) = Job::load(&paper_job()).unwrap();
    let kin = kinematics_from_job(&job);
    let jtext = std::fs::read_to_string(out.join("joints.csv")).unwrap();
    let joints: Vec<[f64; 6]> = jtext
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            std::array::from_fn(|k| f[k + 1].parse::<f64>().unwrap().to_radians())
        })
        .collect();
    let r = read_rapid(&std::fs::read_to_string(out.join("corrected.mod")).unwrap());
    let get = |ty: &str, name: &str| {
        r.data
            .iter()
            .find(|d| d.0 == ty && d.1 == name)
            .unwrap_or_else(|| panic!("{ty} {name}"))
            .2
            .clone()
    };
    // Tool: robot.tool_offset_mm, and the bundled model's spindle (35 kg at 120 mm on the flange axis).
    let tool = get("tooldata", "tTool");
    assert_eq!(tool.list()[0].clone().list_word(), "TRUE");
    let tframe = rapid_pose(&tool.list()[1]);
    assert!((tframe.translation.vector - kin.flange_from_tcp().translation.vector).norm() < 1e-9);
    let load = tool.list()[2].list();
    assert_eq!(load[0].num(), 35.0);
    assert_eq!(load[1].nums(), vec![0.0, 0.0, 120.0]);
    // Work object: the job's world frame in the robot's base frame (the floor mount).
    let wobj = get("wobjdata", "wJob");
    let uframe = rapid_pose(&wobj.list()[3]);
    let base_from_world = kin.world_from_base().inverse();
    assert!((uframe.translation.vector - base_from_world.translation.vector).norm() < 1e-9);
    assert!(uframe.rotation.angle_to(&base_from_world.rotation) < 1e-8);
    // Zones: corner zones of at most half the tolerance (5 µm), orientation zone 0.01°.
    let zone = get("zonedata", "zPath").list().to_vec();
    assert_eq!(zone[0].clone().list_word(), "FALSE");
    let pzone = zone[1].num();
    assert!(
        pzone > 0.0 && pzone <= 2.5e-3 + 1e-9,
        "pzone_tcp {pzone} mm"
    );
    assert!(zone[2].num() >= pzone, "pzone_ori ≥ pzone_tcp");
    // Points: FK of the IK solution at their setpoint, seen through the work object from the base; confdata as
    // the manual defines it from that solution.
    let targets: Vec<&(String, String, Value)> =
        r.data.iter().filter(|d| d.0 == "robtarget").collect();
    let n = targets.len();
    assert!(n > 2 && n < poses.len() / 10, "{n} points");
    let mut pts = Vec::new();
    let mut kept = Vec::new();
    for (k, (t, line)) in targets.iter().zip(&r.lines).enumerate() {
        assert_eq!(t.1, format!("pPoint{k}"));
        let i = line - 2;
        kept.push(i);
        let p = rapid_pose(&t.2);
        let fk = kin.fk(&joints[i]);
        // 0.1 µm of text, then single precision.
        assert!(
            (p.translation.vector - fk.translation.vector).norm() < 0.3e-6,
            "line {line}"
        );
        assert!(p.rotation.angle_to(&fk.rotation) < 1e-6, "line {line}");
        let in_base = uframe * p;
        assert!(
            (in_base.translation.vector - (base_from_world * fk).translation.vector).norm()
                < 0.5e-6
        );
        let cf = t.2.list()[2].nums();
        let q = joints[i].map(f64::to_degrees);
        assert_eq!(
            [cf[0], cf[1], cf[2]],
            [q[0], q[3], q[5]].map(|x| (x / 90.0).floor()),
            "cf1, cf4, cf6 at line {line}"
        );
        // cfx from the Stäubli flags of the same solution (lefty ↔ behind axis 1, enegative ↔ behind the lower
        // arm, wnegative ↔ q5 < 0): the equivalence is pinned on every IK branch below.
        let c = configuration(&kin, &joints[i]);
        let cfx = 4 * (c.shoulder.as_str() == "lefty") as i32
            + 2 * (c.elbow.as_str() == "enegative") as i32
            + (c.wrist.as_str() == "wnegative") as i32;
        assert_eq!(cf[3], cfx as f64, "cfx at line {line}");
        pts.push(p.translation.vector);
    }
    assert_eq!(kept[0], 0);
    assert_eq!(*kept.last().unwrap(), poses.len() - 1);
    // Every setpoint within half the tolerance of the polyline through the points as the controller stores
    // them; with the zones, within the tolerance.
    let worst = polyline_worst(&poses, &kept, &pts);
    assert!(worst <= 2.5e-6, "decimation deviation {worst:e} m");
    assert!(worst + pzone * 1e-3 <= 5e-6 + 1e-12);
    println!(
        "paper case (RAPID): {} setpoints → {n} points, max deviation {:.3} µm (single precision)",
        poses.len(),
        worst * 1e6
    );
    // main(): the joint move to jStart (= the first point's solution), then one MoveL per point in order with a
    // declared speed within the feed, the zone, fine at the end.
    assert_eq!(r.abs_j, 1);
    let js = get("jointtarget", "jStart").list()[0].nums();
    for k in 0..6 {
        assert!(
            (js[k] - joints[0][k].to_degrees()).abs() < 1e-5,
            "jStart {js:?}"
        );
    }
    assert_eq!(
        r.moves.iter().map(|m| m[0].clone()).collect::<Vec<_>>(),
        (1..n).map(|k| format!("pPoint{k}")).collect::<Vec<_>>()
    );
    for (k, m) in r.moves.iter().enumerate() {
        let v = get("speeddata", &m[1]).nums();
        assert!(
            v[0] > 0.0 && v[0] <= job.feed_rate() * 1e3 + 0.1,
            "{m:?} {v:?}"
        );
        assert_eq!(m[2], if k + 2 == n { "fine" } else { "zPath" }, "{m:?}");
        assert_eq!([m[3].as_str(), m[4].as_str()], ["tTool", "wJob"]);
    }
    // --language val3 writes no RAPID module; a language it does not know is refused (exit 2).
    let o = export(&sp, &dir.join("v"), &["--language", "val3"]);
    assert!(o.status.success());
    assert!(dir.join("v/corrected.val3").exists() && !dir.join("v/corrected.mod").exists());
    let o = export(&sp, &dir.join("x"), &["--language", "krl"]);
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rapid_cfx_is_the_geometric_branch_of_every_ik_solution() {
    // cfx (wrist centre behind axis 1, behind the lower arm, q5 < 0) computed from the geometry agrees with the
    // Stäubli flags (x < 0 in joint 1's frame, sign of q3, sign of q5) on every IK branch, all eight occur.
    use robot_proc::export_rapid::confdata;
    let (job, _) = Job::load(&paper_job()).unwrap();
    let kin = kinematics_from_job(&job);
    let mut seen = HashSet::new();
    for q in [
        [0.3, 0.5, 1.2, 0.4, 0.7, 0.2],
        [0.0, -0.2, 2.3, 0.1, -0.5, 0.0],
        [-1.0, 0.1, 1.9, -0.3, 0.4, 1.0],
    ] {
        for s in kin.ik_all(&kin.fk(&q)).unwrap().iter() {
            let c = configuration(&kin, s);
            let want = 4 * (c.shoulder.as_str() == "lefty") as i32
                + 2 * (c.elbow.as_str() == "enegative") as i32
                + (c.wrist.as_str() == "wnegative") as i32;
            let cf = confdata(&kin, s);
            assert_eq!(cf.cfx, want, "{s:?} {c}");
            assert_eq!(cf.cf1, (s[0].to_degrees() / 90.0).floor() as i32);
            seen.insert(cf.cfx);
        }
    }
    assert_eq!(seen.len(), 8, "{seen:?}");
}

/// The programs decimated window by window (`--window-steps`): joints.csv the same bytes, every window's end a
/// point, every setpoint still within the tolerance; a window as long as the program gives the same programs as
/// the default; an error after the first window leaves no robot file.
#[test]
fn windowed_export_keeps_the_window_ends_within_tolerance() {
    let dir = tmp("window");
    let (sp, poses) = corrected_setpoints(&dir);
    let n = poses.len();
    let read = |d: &str, f: &str| std::fs::read(dir.join(d).join(f)).unwrap();
    let o = export(&sp, &dir.join("whole"), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = n.to_string();
    let o = export(&sp, &dir.join("n"), &["--window-steps", &whole]);
    assert!(o.status.success());
    for f in ["joints.csv", "corrected.val3", "corrected.mod"] {
        assert!(read("whole", f) == read("n", f), "{f}: window = {n} steps");
    }
    let o = export(&sp, &dir.join("w"), &["--window-steps", "3000"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(read("whole", "joints.csv") == read("w", "joints.csv"));
    let whole_pts = read_val3(&String::from_utf8(read("whole", "corrected.val3")).unwrap()).points;
    let v = read_val3(&String::from_utf8(read("w", "corrected.val3")).unwrap());
    let kept: Vec<usize> = v.points.iter().map(|p| p.2 - 2).collect();
    // Windows of 3000 steps share their ends: steps 0, 2999, 5998, … are points.
    for end in (0..n).step_by(2999).chain(std::iter::once(n - 1)) {
        assert!(kept.contains(&end), "window end {end} not a point");
    }
    assert!(kept.windows(2).all(|w| w[0] < w[1]));
    assert!(kept.len() > whole_pts.len() && kept.len() <= whole_pts.len() + n.div_ceil(2999));
    let pts: Vec<Vector3<f64>> = v
        .points
        .iter()
        .map(|p| trsf_iso(&p.0).translation.vector)
        .collect();
    let worst = polyline_worst(&poses, &kept, &pts);
    assert!(worst <= 2.5e-6 + 1e-9, "decimation deviation {worst:e} m");
    let r = read_rapid(&String::from_utf8(read("w", "corrected.mod")).unwrap());
    assert_eq!(r.moves.len() + 1, r.lines.len());
    for end in (0..n).step_by(2999).chain(std::iter::once(n - 1)) {
        assert!(
            r.lines.contains(&(end + 2)),
            "RAPID: window end {end} not a point"
        );
    }

    // A malformed row in the second window: located, exit 2, and neither joints.csv nor its partial file.
    let text = std::fs::read_to_string(&sp).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[4999] = lines[4999].replacen(',', ",x", 2);
    let f = dir.join("malformed.csv");
    std::fs::write(&f, lines.join("\n")).unwrap();
    let o = export(&f, &dir.join("bad"), &["--window-steps", "3000"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("malformed.csv:5000"), "{e}");
    for f in [
        "joints.csv",
        "joints.csv.partial",
        "corrected.val3",
        "corrected.mod",
    ] {
        assert!(
            !dir.join("bad").join(f).exists(),
            "{f} left by a failed export"
        );
    }
    let o = export(&sp, &dir.join("one"), &["--window-steps", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--window-steps = 1"));
    let _ = std::fs::remove_dir_all(&dir);
}
