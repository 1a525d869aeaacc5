//! Python bindings of kdsm-core: numpy arrays in and out, errors as Python exceptions.
//! Conversions only; every algorithm lives in kdsm-core.
use pyo3::prelude::*;

mod blend;
mod convert;
mod core;
mod coupling;
mod dynamics;
mod geometry;
mod hairless;
mod io;
mod render;
mod scene_build;
mod styles;
mod water;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    blend::register(m)?;
    core::register(m)?;
    coupling::register(m)?;
    dynamics::register(m)?;
    geometry::register(m)?;
    hairless::register(m)?;
    scene_build::register(m)?;
    render::register(m)?;
    io::register(m)?;
    styles::register(m)?;
    water::register(m)?;
    Ok(())
}
