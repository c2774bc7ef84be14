//! Declarations of the xatlas C++ API, linked from the static library that the `xatlas-rs`
//! crate compiles from its vendored `xatlas.cpp`.
//!
//! Why not the crate's own wrapper: its pre-generated bindings carry MSVC-mangled symbol names
//! (`?Create@xatlas@@…`) that do not link on Linux or macOS, it exposes only `Generate` (we
//! compute and parameterize charts once, then re-pack several times while searching the scale
//! that fills the target resolution), and it hides the `Atlas` fields we must read (width,
//! height, atlas count, utilisation). The layouts below follow `vendor/xatlas.h` of xatlas-rs
//! 0.1.3 field for field; the Itanium-mangled names are those its `libxatlas.a` exports.

#![allow(non_snake_case, dead_code)]

use std::os::raw::{c_int, c_void};

// Link the crate (and with it libxatlas.a and libstdc++) even though we call none of its Rust.
extern crate xatlas_rs;

#[repr(C)]
pub struct Chart {
    pub atlasIndex: u32,
    pub indexArray: *mut u32,
    pub indexCount: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    /// −1 when the vertex is in no atlas (ignored face).
    pub atlasIndex: i32,
    /// In texels of the atlas, not normalized.
    pub uv: [f32; 2],
    /// Index of the input vertex it came from.
    pub xref: u32,
}

#[repr(C)]
pub struct Mesh {
    pub chartArray: *mut Chart,
    pub chartCount: u32,
    pub indexArray: *mut u32,
    pub indexCount: u32,
    pub vertexArray: *mut Vertex,
    pub vertexCount: u32,
}

#[repr(C)]
pub struct Atlas {
    pub width: u32,
    pub height: u32,
    pub atlasCount: u32,
    pub chartCount: u32,
    pub meshCount: u32,
    pub meshes: *mut Mesh,
    pub utilization: *mut f32,
    pub texelsPerUnit: f32,
}

pub const INDEX_FORMAT_UINT32: c_int = 1;

#[repr(C)]
pub struct MeshDecl {
    pub vertexCount: u32,
    pub vertexPositionData: *const c_void,
    pub vertexPositionStride: u32,
    pub vertexNormalData: *const c_void,
    pub vertexNormalStride: u32,
    pub vertexUvData: *const c_void,
    pub vertexUvStride: u32,
    pub indexCount: u32,
    pub indexData: *const c_void,
    pub indexOffset: i32,
    pub indexFormat: c_int,
    pub faceIgnoreData: *const bool,
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ChartOptions {
    pub maxChartArea: f32,
    pub maxBoundaryLength: f32,
    pub proxyFitMetricWeight: f32,
    pub roundnessMetricWeight: f32,
    pub straightnessMetricWeight: f32,
    pub normalSeamMetricWeight: f32,
    pub textureSeamMetricWeight: f32,
    pub maxThreshold: f32,
    pub growFaceCount: u32,
    pub maxIterations: u32,
}

impl Default for ChartOptions {
    /// xatlas's defaults (xatlas.h).
    fn default() -> Self {
        ChartOptions {
            maxChartArea: 0.0,
            maxBoundaryLength: 0.0,
            proxyFitMetricWeight: 2.0,
            roundnessMetricWeight: 0.01,
            straightnessMetricWeight: 6.0,
            normalSeamMetricWeight: 4.0,
            textureSeamMetricWeight: 0.5,
            maxThreshold: 2.0,
            growFaceCount: 32,
            maxIterations: 1,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct PackOptions {
    /// Random placement attempts per chart; 0 is brute force.
    pub attempts: c_int,
    pub texelsPerUnit: f32,
    pub resolution: u32,
    pub maxChartSize: u32,
    pub blockAlign: bool,
    pub conservative: bool,
    pub padding: u32,
}

pub type ProgressFunc = Option<unsafe extern "C" fn(category: c_int, progress: c_int, user: *mut c_void)>;
pub type ParameterizeFunc =
    Option<unsafe extern "C" fn(*const f32, *mut f32, u32, *const u32, u32, bool)>;
pub type PrintFunc = Option<unsafe extern "C" fn(*const std::os::raw::c_char, ...) -> c_int>;

extern "C" {
    #[link_name = "_ZN6xatlas6CreateEv"]
    pub fn Create() -> *mut Atlas;
    #[link_name = "_ZN6xatlas7DestroyEPNS_5AtlasE"]
    pub fn Destroy(atlas: *mut Atlas);
    #[link_name = "_ZN6xatlas7AddMeshEPNS_5AtlasERKNS_8MeshDeclE"]
    pub fn AddMesh(atlas: *mut Atlas, decl: *const MeshDecl) -> c_int;
    #[link_name = "_ZN6xatlas13ComputeChartsEPNS_5AtlasENS_12ChartOptionsEPFvNS_16ProgressCategory4EnumEiPvES5_"]
    pub fn ComputeCharts(atlas: *mut Atlas, options: ChartOptions, progress: ProgressFunc, user: *mut c_void);
    #[link_name = "_ZN6xatlas18ParameterizeChartsEPNS_5AtlasEPFvPKfPfjPKjjbEPFvNS_16ProgressCategory4EnumEiPvESB_"]
    pub fn ParameterizeCharts(atlas: *mut Atlas, func: ParameterizeFunc, progress: ProgressFunc, user: *mut c_void);
    #[link_name = "_ZN6xatlas10PackChartsEPNS_5AtlasENS_11PackOptionsEPFvNS_16ProgressCategory4EnumEiPvES5_"]
    pub fn PackCharts(atlas: *mut Atlas, options: PackOptions, progress: ProgressFunc, user: *mut c_void);
    #[link_name = "_ZN6xatlas8SetPrintEPFiPKczEb"]
    pub fn SetPrint(print: PrintFunc, verbose: bool);
}

/// Owns an `xatlas::Atlas`; destroys it on drop.
pub struct AtlasHandle(pub *mut Atlas);

impl AtlasHandle {
    pub fn new() -> AtlasHandle {
        // SAFETY: Create has no preconditions; it returns a fresh heap object.
        AtlasHandle(unsafe { Create() })
    }
}

impl Drop for AtlasHandle {
    fn drop(&mut self) {
        // SAFETY: the pointer came from Create and is destroyed exactly once.
        unsafe { Destroy(self.0) }
    }
}
