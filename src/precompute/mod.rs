//! precompute: the surface-CNN tables of one (unwrapped mesh, resolution), in one mmap-able,
//! content-addressed file.
//!
//! The stages, each in its module:
//! 1. [`texels`]: rasterize the UV layout (the coverage rule of [`crate::mesh::raster`]), texel size s (median rule),
//!    border texels continued past their chart's border;
//! 2. [`frames`]: tangent frames per texel (paper | vertex | smooth, from [`field`] | direction);
//! 3. [`trace`] + [`taps`]: level-0 geodesic walks and bilinear taps, failure replacement;
//! 4. [`graph`]: the texel graph per level;
//! 5. [`pooling`]: voxel × connected-component groups and their representatives;
//! 6. [`deeper`]: nearest taps of deeper levels with overshoot correction;
//! 7. backward tables by [`crate::tables::transpose`];
//! 8. [`gutter`]: where the surface continues under the unused pixels around each chart;
//!
//! then [`file`] writes it all and maps it back, and [`inspect`](mod@inspect) reads it for humans.
//! [`compute()`] runs the steps; its input is [`Params`] with the [`TangentRule`], its output
//! [`Computed`] with per-level [`LevelStats`], each type in its own module.

pub mod bands;
pub mod cli;
mod compute;
mod computed;
pub mod deeper;
pub mod field;
pub mod file;
pub mod frames;
pub mod graph;
pub mod gutter;
pub mod inspect;
pub mod input;
pub mod invariants;
mod params;
pub mod pooling;
pub mod shapes;
pub mod stage;
pub mod taps;
pub mod texels;
pub mod trace;

pub use compute::{compute, compute_with};
pub use computed::{Computed, LevelStats};
pub use file::{Precompute, FORMAT_VERSION, MAGIC};
pub use inspect::{inspect, inspect_with, InspectOptions};
pub use params::{Params, TangentRule};
