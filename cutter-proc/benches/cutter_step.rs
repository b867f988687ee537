//! Time per cutter step of the paper's case (half-immersion shoulder milling, D10, 2 flutes, 16 slices,
//! dt = 1e-4 s, f_z = 0.1 mm) for the analytic engine and the tri-dexel engine at several spacings, plus the
//! memory of the dexel stock (printed). The tool cuts successive 2 mm layers of a tall stock so that every
//! measured step is a real cutting step (entries are < 2 % of the steps).

use std::f64::consts::PI;

use criterion::{criterion_group, criterion_main, Criterion};
use cutter_proc::{
    paper_case, AnalyticEngine, CutterEngine, DexelEngine, DexelParameters, StockBox, ToolState,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const LX: f64 = 0.1;
const LAYERS: usize = 25;

/// The stock: 100 × 50 × 50 mm; the tool centre runs along y = 0 (material y ≥ 0, ae = 5 mm).
fn stock() -> StockBox {
    StockBox::new([0.0, 0.0, -0.05], [LX, 0.05, 0.0]).unwrap()
}

/// State of step n: layer after layer, each a straight pass from x = −5.2 mm to x = LX − 5 mm at depth 2 mm.
struct Path {
    n: usize,
    per_layer: usize,
    vf: f64,
    rot: UnitQuaternion<f64>,
}

impl Path {
    fn new() -> Self {
        let period = paper_case().parameters.revolution_period();
        let vf = 2e-4 / period;
        let per_layer = ((LX - 0.0048) / (vf * 1e-4)) as usize;
        Self {
            n: 0,
            per_layer,
            vf,
            rot: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        }
    }
    fn next(&mut self) -> ToolState {
        let n = self.n % (self.per_layer * LAYERS);
        self.n += 1;
        let layer = n / self.per_layer;
        let i = n % self.per_layer;
        let t = self.n as f64 * 1e-4;
        let tip = Vector3::new(
            -0.0052 + self.vf * i as f64 * 1e-4,
            0.0,
            -2e-3 * (layer + 1) as f64,
        );
        ToolState {
            time: t,
            pose: Isometry3::from_parts(Translation3::from(tip), self.rot),
            linear_velocity: Vector3::new(self.vf, 0.0, 0.0),
            angular_velocity: Vector3::zeros(),
        }
    }
}

fn bench(c: &mut Criterion) {
    let case = paper_case();
    let mut group = c.benchmark_group("cutter_step");
    {
        let mut eng = AnalyticEngine::new(
            case.tool.clone(),
            case.coefficients,
            case.parameters,
            stock(),
        )
        .unwrap();
        eng.reset(1e-4);
        let mut path = Path::new();
        group.bench_function("analytic", |b| b.iter(|| eng.step(&path.next()).unwrap()));
    }
    for spacing in [0.4e-3, 0.2e-3, 0.1e-3] {
        let dp = DexelParameters {
            spacing,
            ..Default::default()
        };
        let mut eng = DexelEngine::new(
            case.tool.clone(),
            case.coefficients,
            case.parameters,
            stock(),
            dp,
        )
        .unwrap();
        eng.reset(1e-4);
        let w = eng.workpiece();
        println!(
            "dexel spacing {:.1} mm: {} rays, {:.1} MB for the 100 × 50 × 50 mm stock",
            spacing * 1e3,
            w.n_rays(),
            w.memory_bytes() as f64 / 1e6
        );
        let mut path = Path::new();
        // start in the cut
        for _ in 0..3000 {
            eng.step(&path.next()).unwrap();
        }
        group.bench_function(format!("dexel_{:.2}mm", spacing * 1e3), |b| {
            b.iter(|| eng.step(&path.next()).unwrap())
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
