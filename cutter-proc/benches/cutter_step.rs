//! Time per cutter step of the paper's case as shipped (`optimiser-proc/jobs/paper-case.toml`: half-immersion
//! shoulder milling, D10, 2 flutes, 16 slices over the 2.5 mm sliced band, dt = 1e-4 s, f_z = 0.1 mm, the
//! 60 × 50 × 22 mm stock) for the analytic engine and the tri-dexel engine at several spacings, plus the memory
//! of the dexel stock (printed). The tool makes straight 2 mm deep passes along the 60 mm stock; at the end of a
//! pass the stock is restored (`reset`, counted in the timing, ~1 % of it) and the pass starts again, so nearly
//! every measured step is a real cutting step (the entry is 7 % of a pass).

use std::f64::consts::PI;

use criterion::{criterion_group, criterion_main, Criterion};
use cutter_proc::{
    paper_case, AnalyticEngine, CutResult, CutterEngine, CuttingParameters, DexelEngine,
    DexelParameters, StockBox, Tool, ToolState,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const LX: f64 = 0.06;

/// The case's stock, 60 × 50 × 22 mm, its top 2 mm above the tip; the tool centre runs along its y = 0 face
/// (material y ≤ 0: down-milling, ae = 5 mm), as in the job file (shifted to the origin).
fn stock() -> StockBox {
    StockBox::new([0.0, -0.05, -0.022], [LX, 0.0, 0.0]).unwrap()
}

/// The job's cutting parameters: 16 slices over a 2.5 mm band (ap = 2 mm plus margin).
fn parameters() -> CuttingParameters {
    CuttingParameters {
        sliced_height: 2.5e-3,
        ..paper_case().parameters
    }
}

/// A straight pass from x = −5.2 mm to x = LX − 5 mm at depth 2 mm, repeated.
struct Path {
    n: usize,
    per_pass: usize,
    vf: f64,
    rot: UnitQuaternion<f64>,
}

impl Path {
    fn new() -> Self {
        let period = paper_case().parameters.revolution_period();
        let vf = 2e-4 / period;
        let per_pass = ((LX - 0.0048) / (vf * 1e-4)) as usize;
        Self {
            n: 0,
            per_pass,
            vf,
            rot: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        }
    }

    /// The next state, and whether a new pass starts with it (the engine is then reset).
    fn next(&mut self) -> (ToolState, bool) {
        let i = self.n % self.per_pass;
        self.n += 1;
        let t = self.n as f64 * 1e-4;
        let tip = Vector3::new(-0.0052 + self.vf * i as f64 * 1e-4, 0.0, -0.002);
        let st = ToolState {
            time: t,
            pose: Isometry3::from_parts(Translation3::from(tip), self.rot),
            linear_velocity: Vector3::new(self.vf, 0.0, 0.0),
            angular_velocity: Vector3::zeros(),
            tool: 0,
            spindle_speed: None,
        };
        (st, i == 0)
    }
}

fn step(eng: &mut dyn CutterEngine, path: &mut Path) -> CutResult {
    let (st, new_pass) = path.next();
    if new_pass {
        eng.reset(1e-4);
    }
    eng.step(&st).unwrap()
}

fn bench(c: &mut Criterion) {
    let case = paper_case();
    // the job's estimated flute length
    let tool = Tool {
        flute_length: 0.025,
        ..case.tool.clone()
    };
    let mut group = c.benchmark_group("cutter_step");
    {
        let mut eng =
            AnalyticEngine::new(tool.clone(), case.coefficients, parameters(), stock()).unwrap();
        let mut path = Path::new();
        group.bench_function("analytic", |b| b.iter(|| step(&mut eng, &mut path)));
    }
    for spacing in [0.4e-3, 0.2e-3, 0.1e-3] {
        let dp = DexelParameters {
            spacing,
            ..Default::default()
        };
        let mut eng =
            DexelEngine::new(tool.clone(), case.coefficients, parameters(), stock(), dp).unwrap();
        let w = eng.workpiece();
        println!(
            "dexel spacing {:.1} mm: {} rays, {:.1} MB for the 60 × 50 × 22 mm stock",
            spacing * 1e3,
            w.n_rays(),
            w.memory_bytes() as f64 / 1e6
        );
        let mut path = Path::new();
        for _ in 0..3000 {
            step(&mut eng, &mut path);
        }
        group.bench_function(format!("dexel_{:.2}mm", spacing * 1e3), |b| {
            b.iter(|| step(&mut eng, &mut path))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
