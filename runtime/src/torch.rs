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

/// libtorch's intra-op threads for inference: one. The models the runtime
/// serves are small and run a batch per perception or per action chunk;
/// spread over OpenMP threads they spend their time spin-waiting for each
/// other whenever the cores are shared (scoring 200 demos spent 80% of its
/// time in libgomp's spin loop on a loaded 2-core machine). Set once, at
/// the first load; a caller that wants more calls `tch::set_num_threads`
/// after loading.
fn inference_threads() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| tch::set_num_threads(1));
}

impl ModelLoader for TorchLoader {
    fn load(&mut self, path: &Path) -> Result<Box<dyn Model>, RuntimeError> {
        inference_threads();
        let m = CModule::load(path).map_err(|e| RuntimeError::Artifact(format!("cannot load TorchScript model {}: {}", path.display(), brief(&e))))?;
        Ok(Box::new(TorchModel(m)))
    }
}
