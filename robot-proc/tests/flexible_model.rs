//! Pins the model-file boundary of the flexible robot: the bundled TX200 file loads (≈ 1000 kg of moving links,
//! 30 free DOF), and malformed or physically impossible files are rejected with the offending entry / line named.

use robot_proc::flexible::model::TX200_TOML;
use robot_proc::flexible::FlexibleModel;
use robot_proc::RobotError;

fn load(text: &str) -> Result<FlexibleModel, RobotError> {
    FlexibleModel::from_toml_str(text, "test.toml")
}

fn invalid_name(text: &str) -> String {
    match load(text) {
        Err(RobotError::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn bundled_model_loads_with_expected_mass_and_dof() {
    let m = FlexibleModel::tx200_default().unwrap();
    assert_eq!(m.free_names.len(), 30);
    assert_eq!(m.chain.len(), 36);
    // Links 1000 kg (incl. distal beam lumps) + 35 kg spindle.
    assert!(
        (m.total_mass - 1035.0).abs() < 1e-9,
        "total mass {}",
        m.total_mass
    );
    assert!((m.flange_from_tcp.translation.vector.z - 0.25).abs() < 1e-12);
    assert!(m.stiffness.symmetric_eigenvalues().min() > 0.0);
}

#[test]
fn non_positive_link_mass_is_named() {
    let t = TX200_TOML.replacen("mass_kg = 284.0", "mass_kg = -1.0", 1);
    assert_eq!(invalid_name(&t), "links[2].mass_kg");
}

#[test]
fn non_spd_joint_stiffness_is_named() {
    let t = TX200_TOML.replacen(
        "stiffness_nm_per_rad = [[4.00e6, 0.0, 0.0], [0.0, 12.00e6, 0.0], [0.0, 0.0, 12.00e6]]",
        "stiffness_nm_per_rad = [[4.00e6, 9.0e6, 0.0], [9.0e6, 12.00e6, 0.0], [0.0, 0.0, 12.00e6]]",
        1,
    );
    assert_ne!(t, TX200_TOML);
    assert_eq!(invalid_name(&t), "joints[3].stiffness_nm_per_rad");
}

#[test]
fn non_physical_inertia_is_named() {
    let t = TX200_TOML.replacen(
        "inertia_kg_m2 = [0.35, 0.2, 0.35,",
        "inertia_kg_m2 = [0.35, 0.2, 1.35,",
        1,
    );
    assert_ne!(t, TX200_TOML);
    assert_eq!(invalid_name(&t), "links[5].inertia_kg_m2");
}

#[test]
fn beam_length_must_match_kinematics() {
    let t = TX200_TOML.replacen("length_mm = 950.0", "length_mm = 900.0", 1);
    assert_eq!(invalid_name(&t), "beams[link 2].length_mm");
}

#[test]
fn syntax_error_reports_line() {
    let mut lines: Vec<&str> = TX200_TOML.lines().collect();
    let k = lines
        .iter()
        .position(|l| l.starts_with("gravity_m_s2"))
        .unwrap();
    lines[k] = "gravity_m_s2 = [0.0, 0.0, -9.81] ]";
    let t = lines.join("\n");
    match load(&t) {
        Err(RobotError::Parse { file, line, .. }) => {
            assert_eq!(file, "test.toml");
            assert_eq!(line, k + 1);
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

#[test]
fn unknown_key_is_rejected_with_line() {
    let t = TX200_TOML.replacen("[payload]\n", "[payload]\nmass_lb = 3.0\n", 1);
    let k = t.lines().position(|l| l.starts_with("mass_lb")).unwrap() + 1;
    match load(&t) {
        Err(RobotError::Parse { line, message, .. }) => {
            assert_eq!(line, k, "{message}");
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

#[test]
fn integrator_settings_come_from_the_model_file() {
    use robot_proc::flexible::IntegratorParams;
    // The bundled file states the defaults; a file without the section gets them too.
    assert_eq!(
        load(TX200_TOML).unwrap().integrator,
        IntegratorParams::default()
    );
    let start = TX200_TOML.find("[integrator]").unwrap();
    let end = start + TX200_TOML[start..].find("\n\n").unwrap();
    let without = format!("{}{}", &TX200_TOML[..start], &TX200_TOML[end..]);
    assert_eq!(
        load(&without).unwrap().integrator,
        IntegratorParams::default()
    );
    // A value is taken; out of range is named with its section; an unknown key is a parse error with its line.
    let t = TX200_TOML.replacen("rho_inf = 0.8", "rho_inf = 0.5", 1);
    assert_eq!(load(&t).unwrap().integrator.rho_inf, 0.5);
    let t = TX200_TOML.replacen("rho_inf = 0.8", "rho_inf = 1.5", 1);
    assert_eq!(invalid_name(&t), "integrator.rho_inf");
    let t = TX200_TOML.replacen("max_newton_iterations = 25", "max_newton_iterations = 0", 1);
    assert_eq!(invalid_name(&t), "integrator.max_newton_iterations");
    let t = TX200_TOML.replacen("[integrator]\n", "[integrator]\nrho = 0.8\n", 1);
    let k = t.lines().position(|l| l.starts_with("rho =")).unwrap() + 1;
    match load(&t) {
        Err(RobotError::Parse { line, .. }) => assert_eq!(line, k),
        other => panic!("expected Parse, got {other:?}"),
    }
}
