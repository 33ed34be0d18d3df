//! Where the networks run, chosen at run time: the CPU (burn's Flex backend, always built) or a
//! GPU through wgpu (Vulkan, Metal, DirectX 12 or GL), which needs the cargo feature `wgpu`.
//!
//! Tensors and models carry their [`Device`], so a model loaded on one runs there; training,
//! `interpolate`, `eval`, `retarget` and the editor take the choice (`--device`, or the
//! `INBETWEEN_DEVICE` environment variable).

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;
use thiserror::Error;

/// The environment variable that picks the device where no `--device` is given (the editor).
pub const DEVICE_ENV: &str = "INBETWEEN_DEVICE";

/// Where the networks run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Compute {
    /// The CPU, on every core (burn's Flex backend).
    #[default]
    Cpu,
    /// A GPU through wgpu (needs a build with the `wgpu` feature and an adapter).
    Wgpu,
}

/// Why a device could not be had.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
pub enum DeviceError {
    #[error("unknown device `{0}`: expected cpu or wgpu")]
    Unknown(String),
    #[error(
        "this build of inbetween has no GPU backend: build it with the `wgpu` feature (`cargo install --path . --features wgpu`), or use --device cpu"
    )]
    NotBuilt,
    #[error("no GPU for wgpu: {0} (use --device cpu)")]
    NoAdapter(String),
}

impl Compute {
    /// Every choice, in the order `--help` lists them.
    pub const ALL: [Compute; 2] = [Compute::Cpu, Compute::Wgpu];

    /// The name on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Compute::Cpu => "cpu",
            Compute::Wgpu => "wgpu",
        }
    }

    /// Whether this build can run on it at all (the GPU needs the `wgpu` feature).
    #[must_use]
    pub fn is_built(self) -> bool {
        match self {
            Compute::Cpu => true,
            Compute::Wgpu => cfg!(feature = "wgpu"),
        }
    }

    /// The choice in [`DEVICE_ENV`], the CPU where it is unset or empty.
    pub fn from_env() -> Result<Self, DeviceError> {
        match std::env::var(DEVICE_ENV) {
            Ok(v) if !v.trim().is_empty() => v.parse(),
            _ => Ok(Compute::Cpu),
        }
    }

    /// The burn device. The GPU is set up once per process (its first use waits for the
    /// adapter); a machine without one is an error here, not a panic later.
    pub fn device(self) -> Result<Device, DeviceError> {
        match self {
            Compute::Cpu => Ok(cpu_device()),
            Compute::Wgpu => gpu(),
        }
    }

    /// Threads a training step splits its batch over by default: every core on the CPU, one
    /// on a GPU (which runs the whole batch at once).
    #[must_use]
    pub fn default_threads(self) -> usize {
        match self {
            Compute::Cpu => crate::parallel::default_threads(),
            Compute::Wgpu => 1,
        }
    }
}

/// The CPU, which every build has (what a GPU that cannot be had falls back to).
#[must_use]
pub fn cpu_device() -> Device {
    Device::flex()
}

/// The device a model's weights are on, for inference (without autodiff; the CPU for a model
/// without weights).
pub(crate) fn model_device<M: burn::module::Module>(model: &M) -> Device {
    model
        .devices()
        .into_iter()
        .next()
        .map_or_else(cpu_device, Device::without_autodiff)
}

#[cfg(feature = "wgpu")]
fn gpu() -> Result<Device, DeviceError> {
    use std::sync::OnceLock;
    // burn refuses a second set-up of the same runtime, so keep the first answer.
    static GPU: OnceLock<Result<Device, DeviceError>> = OnceLock::new();
    GPU.get_or_init(|| {
        Device::wgpu_options()
            .init()
            .map_err(|e| DeviceError::NoAdapter(e.to_string()))
    })
    .clone()
}

#[cfg(not(feature = "wgpu"))]
fn gpu() -> Result<Device, DeviceError> {
    Err(DeviceError::NotBuilt)
}

impl fmt::Display for Compute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Compute {
    type Err = DeviceError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        Compute::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| DeviceError::Unknown(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Tensor;

    #[test]
    fn names_parse_back_and_unknown_ones_are_refused() {
        for c in Compute::ALL {
            assert_eq!(c.name().parse::<Compute>(), Ok(c));
            assert_eq!(c.to_string().to_uppercase().parse::<Compute>(), Ok(c));
        }
        let err = "cuda".parse::<Compute>().unwrap_err().to_string();
        assert!(err.contains("cuda") && err.contains("cpu or wgpu"), "{err}");
        assert_eq!(Compute::default(), Compute::Cpu);
        assert!(Compute::Cpu.is_built());
        assert_eq!(Compute::Wgpu.default_threads(), 1);
    }

    #[test]
    fn the_cpu_device_computes() {
        let device = Compute::Cpu.device().expect("the CPU is always there");
        let x = Tensor::<1>::from_floats([1.0, 2.0, 3.0], &device);
        let sum: f32 = (x * 2.0).sum().into_scalar();
        assert!((sum - 12.0).abs() < 1e-6);
    }

    /// Without the `wgpu` feature the GPU is a clear error, not a panic.
    #[cfg(not(feature = "wgpu"))]
    #[test]
    fn the_gpu_without_the_feature_says_how_to_get_it() {
        assert!(!Compute::Wgpu.is_built());
        let err = Compute::Wgpu.device().unwrap_err();
        assert_eq!(err, DeviceError::NotBuilt);
        assert!(err.to_string().contains("--features wgpu"), "{err}");
    }

    /// With the `wgpu` feature: a small product on the GPU (lavapipe where there is no GPU)
    /// matches the CPU's, or the test says why it could not run.
    #[cfg(feature = "wgpu")]
    #[test]
    fn the_gpu_computes_what_the_cpu_does_or_says_why_not() {
        let gpu = match Compute::Wgpu.device() {
            Ok(d) => d,
            Err(e) => {
                eprintln!("skipped: {e}");
                return;
            }
        };
        let cpu = Compute::Cpu.device().unwrap();
        let values: Vec<f32> = (0..64).map(|i| (i as f32 * 0.37).sin()).collect();
        let on = |d: &Device| {
            let a = Tensor::<1>::from_floats(values.as_slice(), d).reshape([8, 8]);
            let p = a.clone().matmul(a.transpose());
            p.into_data().to_vec::<f32>().unwrap()
        };
        for (g, c) in on(&gpu).iter().zip(on(&cpu)) {
            assert!((g - c).abs() < 1e-4, "{g} vs {c}");
        }
    }
}
