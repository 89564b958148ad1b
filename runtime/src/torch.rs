//! The TorchScript backend (cargo feature `torch`, via `tch`): loads `.pt`
//! files saved by `torch.jit.save` or by `tch` itself and runs them on CPU.

use crate::bindings::{Model, ModelLoader};
use crate::RuntimeError;
use std::path::Path;
use tch::{CModule, Kind, Tensor};

#[derive(Debug, Default)]
pub struct TorchLoader;

/// libtorch's message without the C++ stack it appends.
fn brief(e: &tch::TchError) -> String {
    let text = e.to_string();
    let cut = text.find("\nException raised from").or_else(|| text.find("\nframe #")).unwrap_or(text.len());
    text[..cut].trim_end().to_string()
}

struct TorchModel(CModule);

impl Model for TorchModel {
    fn forward(&mut self, input: &[f32], shape: &[usize]) -> Result<Vec<f32>, RuntimeError> {
        let dims: Vec<i64> = shape.iter().map(|&d| d as i64).collect();
        let x = Tensor::from_slice(input).reshape(dims.as_slice());
        let y = tch::no_grad(|| self.0.forward_ts(&[x])).map_err(|e| RuntimeError::Artifact(format!("TorchScript forward failed: {}", brief(&e))))?;
        let y = y.to_kind(Kind::Float).flatten(0, -1);
        Vec::<f32>::try_from(&y).map_err(|e| RuntimeError::Artifact(format!("TorchScript output is not a float tensor: {}", brief(&e))))
    }
}

impl ModelLoader for TorchLoader {
    fn load(&mut self, path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        let m = CModule::load(path).map_err(|e| RuntimeError::Artifact(format!("cannot load TorchScript model {}: {}", path.display(), brief(&e))))?;
        Ok(Box::new(TorchModel(m)))
    }
}
