//! Where tensors live: CUDA when libtorch sees a GPU (unless CPU is asked
//! for), the CPU otherwise, with libtorch's intra-op threads set to the
//! cores this process may use.

use tch::Device;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeviceChoice {
    /// CUDA if available, else CPU.
    Auto,
    Cpu,
}

/// The device to train on, and its name for reports.
pub fn select(choice: DeviceChoice) -> (Device, String) {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    tch::set_num_threads(threads as i32);
    match choice {
        DeviceChoice::Auto if tch::Cuda::is_available() => (Device::Cuda(0), "cuda:0".into()),
        _ => (Device::Cpu, format!("cpu ({threads} threads)")),
    }
}
