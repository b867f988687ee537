//! Pins the job-file interface: parameter structs deserialise from partial TOML with the documented defaults,
//! and round-trip through TOML unchanged.

use trajectory::{BlendPlacement, Overlay, ParseOptions, PathParameters, ProfileLimits};

#[test]
fn defaults_are_the_documented_values() {
    let p = PathParameters::default();
    assert_eq!(p.node_spacing, 1e-3);
    assert!((p.tool_orientation * nalgebra::Vector3::z() + nalgebra::Vector3::z()).norm() < 1e-15);
    let l = ProfileLimits::default();
    assert_eq!((l.v_max, l.a_max, l.j_max), (0.1, 1.0, 10.0));
    let o = ParseOptions::default();
    assert_eq!(o.arc_radius_tolerance, 5e-6);
    assert_eq!(o.start_position, [0.0; 3]);
}

#[test]
fn partial_toml_fills_defaults() {
    let p: PathParameters = toml::from_str("node_spacing = 0.0005").unwrap();
    assert_eq!(p.node_spacing, 5e-4);
    assert_eq!(
        p.tool_orientation,
        PathParameters::default().tool_orientation
    );
    let l: ProfileLimits = toml::from_str("a_max = 2.5").unwrap();
    assert_eq!((l.v_max, l.a_max, l.j_max), (0.1, 2.5, 10.0));
    let o: Overlay = toml::from_str("s_a = 0.01\ns_b = 0.03\nlevel = 0.02").unwrap();
    assert_eq!(o, Overlay::inside(0.01, 0.03, 0.02));
    let o: Overlay =
        toml::from_str("s_a = 0.01\ns_b = 0.03\nlevel = 0.02\nplacement = \"Outside\"").unwrap();
    assert_eq!(o.placement, BlendPlacement::Outside);
}

#[test]
fn toml_round_trip() {
    let p = PathParameters {
        node_spacing: 2e-3,
        world_from_program: nalgebra::Isometry3::new(
            nalgebra::Vector3::new(1.0, 0.2, 0.5),
            nalgebra::Vector3::new(0.0, 0.0, 0.3),
        ),
        ..PathParameters::default()
    };
    let text = toml::to_string(&p).unwrap();
    let back: PathParameters = toml::from_str(&text).unwrap();
    assert_eq!(back, p, "{text}");
}
