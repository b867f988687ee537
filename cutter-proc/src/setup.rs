//! Job → cutting case and engine: the tool, coefficients, cutting parameters and stock box a job describes
//! (SI), the sliced band height, and the engine the job or the command line chose ([`job::Engine`]). Reads the
//! job (the `job` crate); knows nothing of IPC.

use job::{mm3, Engine, Job};

use crate::analytic::AnalyticEngine;
use crate::dexel::{DexelEngine, DexelParameters};
use crate::engine::CutterEngine;
use crate::error::CutterError;
use crate::stock::StockBox;
use crate::tool::{CuttingCoefficients, CuttingParameters, Tool};

/// Tool, coefficients and cutting parameters of a job, with its stock box.
pub fn case_from_job(
    job: &Job,
) -> Result<(Tool, CuttingCoefficients, CuttingParameters, StockBox), CutterError> {
    let t = &job.tool;
    let tool = Tool::from_mm_deg(t.diameter_mm, &t.pitch_deg, t.helix_deg, t.flute_length_mm)?;
    let c = &job.cutting;
    let [ktc, krc, kac] = c.shear_coefficients_mpa;
    let [kte, kre, kae] = c.edge_coefficients_n_per_mm;
    let coefficients = CuttingCoefficients::from_mpa_n_per_mm(ktc, krc, kac, kte, kre, kae);
    let parameters = CuttingParameters {
        spindle_speed: job.spindle_speed(),
        axial_slices: c.axial_slices,
        sliced_height: sliced_height(job),
    };
    parameters.validate(&tool)?;
    let stock = StockBox::new(mm3(job.stock.min_mm), mm3(job.stock.max_mm))?;
    Ok((tool, coefficients, parameters, stock))
}

/// Build the engine `engine` for a job.
pub fn engine_from_job(job: &Job, engine: Engine) -> Result<Box<dyn CutterEngine>, CutterError> {
    let (tool, coefficients, parameters, stock) = case_from_job(job)?;
    match engine {
        Engine::Analytic => Ok(Box::new(AnalyticEngine::new(
            tool,
            coefficients,
            parameters,
            stock,
        )?)),
        Engine::Dexel => dexel_from_job(job, tool, coefficients, parameters, stock),
    }
}

/// The tri-dexel engine of a job (`cutting.dexel_spacing_mm`, else the default spacing).
fn dexel_from_job(
    job: &Job,
    tool: Tool,
    coefficients: CuttingCoefficients,
    parameters: CuttingParameters,
    stock: StockBox,
) -> Result<Box<dyn CutterEngine>, CutterError> {
    let mut p = DexelParameters::default();
    if let Some(s) = job.cutting.dexel_spacing_mm {
        p.spacing = s * 1e-3;
    }
    Ok(Box::new(DexelEngine::new(
        tool,
        coefficients,
        parameters,
        stock,
        p,
    )?))
}

/// The sliced band height of a job (m): `cutting.sliced_height_mm`, else [`default_sliced_height`].
pub fn sliced_height(job: &Job) -> f64 {
    job.cutting
        .sliced_height_mm
        .map_or_else(|| default_sliced_height(job), |h| h * 1e-3)
}

/// Default height of the sliced band (m): the stock's largest extent above the tool tip along the tool axis
/// over the path points (`Job::path_points`: the straight pass's ends, or a program's feed moves), i.e. the
/// axial depth of cut at the deepest point of the path, plus 0.5 mm for deflection, within the flute length.
pub fn default_sliced_height(job: &Job) -> f64 {
    let axis = job.tool_axis();
    let (lo, hi) = (mm3(job.stock.min_mm), mm3(job.stock.max_mm));
    let mut ap: f64 = 0.0;
    for p in job.path_points() {
        for i in 0..8 {
            let c = [
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            ];
            // Height above the tip = along −axis (the axis points from the spindle to the tip).
            let h = -((c[0] - p[0]) * axis[0] + (c[1] - p[1]) * axis[1] + (c[2] - p[2]) * axis[2]);
            ap = ap.max(h);
        }
    }
    let flute = job.tool.flute_length_mm * 1e-3;
    (ap + 0.5e-3).clamp(0.1e-3, flute)
}
