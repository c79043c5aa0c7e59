//! Sampling across mip levels on both sides: the GLSL sampler or the driver's `VkSampler` and
//! the CPU reference ([`crate::reference::lod`]) on the same chain, points and LOD inputs,
//! with the bounds that relate them: the GLSL's own `log2` freedom for `lod.comp`, the spec's
//! freedom in `rho`, `lambda` and `delta` (and the device's [`DriverPolicy`]) for the driver.
//! The shared step of the LOD cases, `texmap sample` and `texmap volume` across levels, and
//! the demo.

use crate::compare::DriverPolicy;
use crate::gpu::ops::sample::LodPoints;
use crate::gpu::DeviceInfo;
use crate::params::lod::{LodParams, Mipmap, SOURCE_EXPLICIT};
use crate::params::sampler::SamplerParams;
use crate::reference::lod::{Freedom, LodInput, LodReference, LodSample};
use crate::reference::sampler::{Coord, Precision, TexelSource};
use crate::reference::tolerance::driver_precision;
use crate::texture::Format;

/// The GPU's per-sample LOD input ([`LodPoints`]) of a list of reference inputs, one column
/// per kind (a list holds one kind: explicit LODs, 2D or 3D gradients).
pub struct LodColumns {
    lods: Vec<f32>,
    grads: Vec<[f32; 4]>,
    grads3: Vec<[f32; 6]>,
}

impl LodColumns {
    /// The columns of `ins`.
    pub fn new(ins: &[LodInput]) -> Self {
        let mut c = Self {
            lods: Vec::new(),
            grads: Vec::new(),
            grads3: Vec::new(),
        };
        for i in ins {
            match *i {
                LodInput::Lod(l) => c.lods.push(l),
                LodInput::Grad(g) => c.grads.push(g),
                LodInput::Grad3(g) => c.grads3.push(g),
            }
        }
        c
    }

    /// The GPU's input for LOD `source` on an image of `dims` axes.
    pub fn points(&self, source: u32, dims: usize) -> LodPoints<'_> {
        match (source, dims) {
            (SOURCE_EXPLICIT, _) => LodPoints::Lod(&self.lods),
            (_, 3) => LodPoints::Grad3(&self.grads3),
            _ => LodPoints::Grad(&self.grads),
        }
    }
}

/// The reference's samples at `pts` with `ins` under `freedom` and the per-level `prec`: the
/// values and bounds a backend's samples are held to, point by point.
pub fn samples<T: TexelSource, C: Coord>(
    reference: &LodReference<T>,
    pts: &[C],
    ins: &[LodInput],
    freedom: Freedom,
    prec: &Precision,
) -> Vec<LodSample> {
    pts.iter()
        .zip(ins)
        .map(|(p, i)| reference.sample(*p, *i, freedom, prec))
        .collect()
}

/// What the driver's `VkSampler` across levels is held to on one device: each level's
/// driver precision, the spec's LOD freedom with the device's policy, and why.
pub struct DriverBound {
    /// The per-level precision ([`driver_precision`], plus the policy's mip-linear slack).
    pub prec: Precision,
    /// Why `prec` is what it is.
    pub why: String,
    /// The spec's freedom with the policy's `lambda` slack and the device's
    /// `mipmapPrecisionBits`.
    pub freedom: Freedom,
    /// The device's policy.
    pub policy: DriverPolicy,
}

impl DriverBound {
    /// The bound for `sampler` on a `format` image of `dims` axes sampled with `lod` on the
    /// device `info` describes. Mip-linear adds the policy's slack where the driver blends the
    /// two levels in fixed point.
    pub fn new(
        info: &DeviceInfo,
        sampler: &SamplerParams,
        format: Format,
        dims: usize,
        lod: &LodParams,
    ) -> Self {
        let (mut prec, mut why) =
            driver_precision(sampler, format, info.sub_texel_precision_bits, dims);
        let policy = DriverPolicy::for_driver(info.driver_id);
        if lod.mipmap == Mipmap::Linear as u32 {
            if let Some((slack, lerp)) = policy.mip_lerp_slack(sampler, format, dims) {
                prec.value_abs += slack;
                why.push_str(&format!("; {lerp}"));
            }
        }
        let freedom = Freedom::Spec {
            lambda_slack: policy.lambda_slack,
            mip_bits: info.mipmap_precision_bits,
        };
        Self {
            prec,
            why,
            freedom,
            policy,
        }
    }

    /// The reference's samples under this bound (see [`samples`]).
    pub fn samples<T: TexelSource, C: Coord>(
        &self,
        reference: &LodReference<T>,
        pts: &[C],
        ins: &[LodInput],
    ) -> Vec<LodSample> {
        samples(reference, pts, ins, self.freedom, &self.prec)
    }
}
