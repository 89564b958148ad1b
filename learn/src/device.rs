//! Where tensors live: CUDA when libtorch sees a GPU (unless CPU is asked
//! for), the CPU otherwise, with one libtorch intra-op thread.

use tch::Device;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeviceChoice {
    /// CUDA if available, else CPU.
    Auto,
    Cpu,
}

/// The device to train on, and its name for reports. On the CPU libtorch
/// gets one intra-op thread: the networks are small and their batches are
/// a few thousand points, so OpenMP threads mostly spin-wait for each
/// other, and on shared cores (a laptop building, a CI runner) that spinning
/// made training several times slower than one thread. Run label sets or
/// folds as separate processes to use more cores.
pub fn select(choice: DeviceChoice) -> (Device, String) {
    tch::set_num_threads(1);
    match choice {
        DeviceChoice::Auto if tch::Cuda::is_available() => (Device::Cuda(0), "cuda:0".into()),
        _ => (Device::Cpu, "cpu (1 thread)".into()),
    }
}
