//! What the job crate's tests share: a valid job text (the paper's tool and cutting data, a straight pass) and
//! helpers that write a job with programs into a fresh folder and find a line.
#![allow(dead_code)]

use job::JobSource;

pub const SAMPLE: &str = r#"
[simulation]
dt_s = 1e-4

[tool]
diameter_mm = 10.0
pitch_deg = [170.0, 190.0]
helix_deg = 30.0
flute_length_mm = 25.0

[cutting]
spindle_speed_rpm = 11250.0
feed_per_tooth_mm = 0.1
axial_slices = 16
shear_coefficients_mpa = [733.5, 346.5, 127.9]
edge_coefficients_n_per_mm = [13.0, 10.0, 2.8]

[stock]
min_mm = [1350.0, 0.0, 300.0]
max_mm = [1450.0, 50.0, 330.0]

[robot]
base_position_mm = [0.0, 0.0, 0.0]
base_rpy_deg = [0.0, 0.0, 0.0]
tool_offset_mm = [0.0, 0.0, 250.0]
reference_configuration_deg = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0]

[path]
start_mm = [1340.0, 5.0, 328.0]
end_mm = [1460.0, 5.0, 328.0]
tool_axis = [0.0, 0.0, -1.0]
"#;

pub fn src(text: &str) -> JobSource {
    JobSource {
        file: "job.toml".into(),
        text: text.into(),
    }
}

/// SAMPLE with `[path]` replaced by `path`, written with the given programs into a fresh folder.
pub fn program_job(name: &str, path: &str, programs: &[(&str, &str)]) -> JobSource {
    let dir = std::env::temp_dir().join(format!("ipc-job-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (f, t) in programs {
        std::fs::write(dir.join(f), t).unwrap();
    }
    let head = &SAMPLE[..SAMPLE.find("[path]").unwrap()];
    JobSource {
        file: dir.join("job.toml").display().to_string(),
        text: format!("{head}[path]\n{path}"),
    }
}

pub fn line(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}
