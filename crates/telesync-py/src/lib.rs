//! `import telesync`: telesync's robot models, the paper's controller, scenarios and the
//! experiment from Python, numpy arrays in and out.
//!
//! A thin layer over the Rust API a Rust embedder uses: [`robot`] (`telesync_core` kinematics
//! and dynamics), [`params`] and [`controller`] (`telesync_core::control`), [`report`] (the
//! step's `StepReport` by field name), [`scenario`] and [`run`] (`telesync_sim`). Errors become
//! `ValueError` with the Rust message, a rejected step `telesync.StepError` ([`errors`]).

use pyo3::prelude::*;

pub mod controller;
pub mod convert;
pub mod errors;
pub mod params;
pub mod report;
pub mod robot;
pub mod run;
pub mod scenario;

/// The extension module, `telesync._telesync`, re-exported by `telesync/__init__.py`.
#[pymodule]
fn _telesync(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<robot::Robot>()?;
    m.add_class::<params::PyParams>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<controller::PaperMaster>()?;
    m.add_class::<controller::Plant>()?;
    m.add_class::<report::StepResult>()?;
    m.add_class::<scenario::Scenario>()?;
    m.add("StepError", m.py().get_type::<errors::StepError>())?;
    m.add_function(wrap_pyfunction!(scenario::default_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::run, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
