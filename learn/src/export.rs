//! TorchScript export: a Rust-side forward function traced into a
//! `CModule` (`create_by_tracing`, as `runtime/examples/make_models.rs`
//! does) and saved through a temporary file, so the runtime loads it as it
//! loads a model saved by `torch.jit.save` in Python.

use crate::error::LearnError;
use std::path::Path;
use tch::{CModule, Tensor};

/// Traces `forward` on `example` and saves the module to `path`.
pub fn save_traced(name: &str, example: &Tensor, path: &Path, forward: &mut dyn FnMut(&Tensor) -> Tensor) -> Result<(), LearnError> {
    let module = CModule::create_by_tracing(name, "forward", &[example.shallow_clone()], &mut |xs: &[Tensor]| vec![forward(&xs[0])])
        .map_err(|e| LearnError::new(format!("tracing {name} failed: {e}")))?;
    let tmp = crate::files::staging(path);
    module.save(&tmp).map_err(|e| LearnError::at(path, None, format!("cannot save the TorchScript model: {e}")))?;
    crate::files::commit(&tmp, path)
}
