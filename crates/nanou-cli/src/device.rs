//! `--device`: the compute device of `train` and `cv` jobs.

use anyhow::bail;
use burn::prelude::Device;
use clap::ValueEnum;

/// Compute device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DeviceArg {
    /// burn's pure-Rust flex CPU backend.
    Cpu,
    /// burn's CUDA backend (build with `--features cuda`).
    Cuda,
}

/// The burn device for `arg`; CUDA only in a `--features cuda` build, and only with a driver
/// and a GPU.
pub fn device(arg: DeviceArg) -> anyhow::Result<Device> {
    match arg {
        DeviceArg::Cpu => Ok(Device::flex()),
        #[cfg(feature = "cuda")]
        DeviceArg::Cuda => cuda_device(),
        #[cfg(not(feature = "cuda"))]
        DeviceArg::Cuda => bail!("--device cuda needs a build with `--features cuda`"),
    }
}

/// burn's CUDA runtime loads the driver on first use and panics when it is missing, so look
/// for the driver and a GPU first and say which is missing.
#[cfg(feature = "cuda")]
fn cuda_device() -> anyhow::Result<Device> {
    use cudarc::driver::{result, sys};
    // SAFETY: only tries to load the driver library; nothing in it is called yet.
    if !unsafe { sys::is_culib_present() } {
        bail!("--device cuda: this machine has no CUDA driver (libcuda.so not found; LD_LIBRARY_PATH is searched); use --device cpu");
    }
    result::init().map_err(|e| anyhow::anyhow!("--device cuda: the CUDA driver failed to start ({e}); use --device cpu"))?;
    match result::device::get_count() {
        Ok(n) if n > 0 => Ok(Device::cuda(0)),
        Ok(_) => bail!("--device cuda: the CUDA driver sees no GPU; use --device cpu"),
        Err(e) => bail!("--device cuda: counting GPUs failed ({e}); use --device cpu"),
    }
}
