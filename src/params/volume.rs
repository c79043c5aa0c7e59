//! Parameters of 3D (volume) sampling (`shaders/volume.comp`, `shaders/volume_driver.comp`,
//! `src/reference/volume.rs`): the sampler, the volume's size and format, and either a point
//! count or an axis-aligned output grid.
//!
//! # The grid's coordinates
//!
//! Output voxel `(px, py, pz)` samples `uvw[a] = origin[a] + step[a] * (p[a] + 0.5)`, in f32 in
//! that order with no fused multiply-add, on both sides (see [`VolumeParams::grid_uvw`]).

use bytemuck::{Pod, Zeroable};

use super::sampler::SamplerParams;

/// Sample at the coordinates of a points buffer.
pub const MODE_POINTS: u32 = 0;
/// Sample over an axis-aligned output grid.
pub const MODE_GRID: u32 = 1;

/// Volume sampling parameters, 128 bytes of push constants.
///
/// GLSL mirror (`shaders/volume.comp`): `Sampler smp; uvec3 size; uint format; uint count, mode,
/// grid_base, grid_slices; uvec3 grid_size; uint grid_pitch; vec3 grid_origin; float pad2; vec3 grid_step;
/// float pad3;`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct VolumeParams {
    /// The sampler description (w is the third axis).
    pub sampler: SamplerParams,
    /// Volume size in voxels.
    pub size: [u32; 3],
    /// Voxel format code (`texture::Format as u32`).
    pub format: u32,
    /// Number of samples in this dispatch.
    pub count: u32,
    /// `MODE_POINTS` or `MODE_GRID`.
    pub mode: u32,
    /// Grid mode: this dispatch's first output slice (large grids are split by slices).
    pub grid_base: u32,
    /// Grid mode: the number of slices in this dispatch (its workgroups cover exactly these).
    pub grid_slices: u32,
    /// Grid mode: output size.
    pub grid_size: [u32; 3],
    /// Grid tiles: results per output row in the results buffer (the width rounded up to
    /// whole tiles); 0 otherwise (rows are `grid_size[0]` long).
    pub grid_pitch: u32,
    /// Grid mode: uvw at output position 0 (the corner of voxel 0).
    pub grid_origin: [f32; 3],
    /// Padding, kept 0.
    pub pad2: f32,
    /// Grid mode: uvw step per output voxel.
    pub grid_step: [f32; 3],
    /// Padding, kept 0.
    pub pad3: f32,
}

const _: () = assert!(std::mem::size_of::<VolumeParams>() == 128);

/// An axis-aligned output grid: `size` samples, `uvw = origin + step * (p + 0.5)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeGrid {
    /// Output size.
    pub size: [u32; 3],
    /// uvw at position 0.
    pub origin: [f32; 3],
    /// uvw step per output voxel.
    pub step: [f32; 3],
}

impl VolumeGrid {
    /// The unit cube sampled at `size` cell centres.
    pub fn unit(size: [u32; 3]) -> Self {
        Self {
            size,
            origin: [0.0; 3],
            step: size.map(|n| (1.0 / n.max(1) as f64) as f32),
        }
    }

    /// A `width` x `height` slice of the unit square at `w` along the given axis (0 = x,
    /// 1 = y, 2 = z); the other two axes span the image (x right, y down; for an x slice y
    /// right, z down; for a y slice x right, z down).
    pub fn slice(axis: usize, w: f32, width: u32, height: u32) -> (Self, [usize; 3]) {
        // Axis order: image x, image y, slice axis.
        let order = match axis {
            0 => [1, 2, 0],
            1 => [0, 2, 1],
            _ => [0, 1, 2],
        };
        let mut origin = [0f32; 3];
        let mut step = [0f32; 3];
        step[order[0]] = (1.0 / width as f64) as f32;
        step[order[1]] = (1.0 / height as f64) as f32;
        origin[order[2]] = w;
        let mut size = [1u32; 3];
        size[order[0]] = width;
        size[order[1]] = height;
        (Self { size, origin, step }, order)
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.size.iter().map(|&n| n as usize).product()
    }

    /// The uvw of grid sample `p` (f32 arithmetic, as the shader does it).
    pub fn uvw(&self, p: [u32; 3]) -> [f32; 3] {
        let mut out = [0f32; 3];
        for a in 0..3 {
            let f = p[a] as f32 + 0.5;
            let d = self.step[a] * f;
            out[a] = self.origin[a] + d;
        }
        out
    }

    /// Every sample's uvw, x fastest, then y, then z.
    pub fn points(&self) -> Vec<[f32; 3]> {
        let mut v = Vec::with_capacity(self.count());
        for z in 0..self.size[2] {
            for y in 0..self.size[1] {
                for x in 0..self.size[0] {
                    v.push(self.uvw([x, y, z]));
                }
            }
        }
        v
    }
}

impl VolumeParams {
    /// The uvw of grid sample `p` for these parameters' grid.
    pub fn grid_uvw(&self, p: [u32; 3]) -> [f32; 3] {
        VolumeGrid {
            size: self.grid_size,
            origin: self.grid_origin,
            step: self.grid_step,
        }
        .uvw(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_grid_hits_cell_centres_and_slices_hold_one_axis() {
        let g = VolumeGrid::unit([4, 2, 1]);
        assert_eq!(g.uvw([0, 0, 0]), [0.125, 0.25, 0.5]);
        assert_eq!(g.points().len(), 8);
        let (s, order) = VolumeGrid::slice(0, 0.3, 5, 7);
        assert_eq!(order, [1, 2, 0]);
        assert_eq!(s.size, [1, 5, 7]);
        assert!(s.points().iter().all(|p| p[0] == 0.3));
    }
}
