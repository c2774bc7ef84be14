//! Declarations of the xatlas C++ API, linked from the static library `libxatlas.a` that the
//! `xatlas-rs` crate compiles from its vendored `vendor/xatlas.cpp`.
//!
//! Why not the crate's own wrapper: its pre-generated bindings carry MSVC-mangled symbol names
//! (`?Create@xatlas@@…`) that do not link on Linux or macOS; its wrapper runs only `Generate`
//! (charting, parameterization and xatlas's packing in one call), while we call the three steps
//! ourselves so that xatlas's packing can be a quick one into a resizable atlas (we take only
//! each chart's parameterization from it and pack with [`super::pack`]); and it ignores
//! `AddMesh`'s error and slices the output arrays without checking them for null.
//!
//! The layouts below follow `vendor/xatlas.h` of xatlas-rs 0.1.3 (pinned with `=0.1.3` in
//! Cargo.toml, since nothing else ties them to the header) field for field; the sizes, alignments
//! and field offsets that header gives under the 64-bit C ABIs of Linux and macOS are asserted at
//! compile time below. The Itanium-mangled names are those its `libxatlas.a` exports.

#![allow(non_snake_case)]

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
    /// A fresh atlas, or `None` when xatlas could not allocate one (`Create` returns null).
    pub fn new() -> Option<AtlasHandle> {
        // SAFETY: Create has no preconditions; it returns a fresh heap object or null.
        let atlas = unsafe { Create() };
        (!atlas.is_null()).then_some(AtlasHandle(atlas))
    }
}

impl Drop for AtlasHandle {
    fn drop(&mut self) {
        // SAFETY: the pointer came from Create, is not null (see `new`) and is destroyed once.
        unsafe { Destroy(self.0) }
    }
}

/// One of xatlas's output arrays (`pointer`, `count`) as a slice. xatlas leaves the pointer
/// null for an empty array, which `slice::from_raw_parts` does not allow, so a zero count gives
/// an empty slice whatever the pointer; a null pointer with a non-zero count is an error.
///
/// # Safety
/// When `count > 0` and `ptr` is not null, `ptr` must point at `count` initialized values that
/// stay valid and unchanged for `'a` (in practice: until the atlas is packed again or destroyed).
pub unsafe fn array<'a, T>(ptr: *const T, count: u32) -> Result<&'a [T], String> {
    if count == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("xatlas returned a null array of {count} elements"));
    }
    if !ptr.is_aligned() {
        return Err(format!("xatlas returned a misaligned array of {count} elements"));
    }
    // SAFETY: non-null, aligned, and by the caller's contract `count` live values.
    Ok(unsafe { std::slice::from_raw_parts(ptr, count as usize) })
}

/// The layouts of `vendor/xatlas.h` (xatlas-rs 0.1.3) under the LP64 C ABI (x86-64 and AArch64
/// Linux/macOS): 4-byte `uint32_t`/`int32_t`/`float`/`int` (including the unscoped enums
/// `IndexFormat::Enum` and `ProgressCategory::Enum`), 1-byte `bool`, 8-byte pointers, each
/// field at the next multiple of its alignment and the size rounded up to the struct's
/// alignment. A mismatch here means the declarations above no longer say what the C++ side
/// reads and writes, and the build stops. The numbers are worked out from the header by hand:
/// having the C++ compiler state them (a `cc` build step with `static_assert`s) would need the
/// vendored header's path, which xatlas-rs does not export (it declares no `links` key).
#[cfg(target_pointer_width = "64")]
const _: () = {
    use std::mem::{align_of, offset_of, size_of};
    // struct Chart { uint32_t atlasIndex; uint32_t *indexArray; uint32_t indexCount; }
    assert!(size_of::<Chart>() == 24 && align_of::<Chart>() == 8);
    assert!(offset_of!(Chart, atlasIndex) == 0);
    assert!(offset_of!(Chart, indexArray) == 8);
    assert!(offset_of!(Chart, indexCount) == 16);
    // struct Vertex { int32_t atlasIndex; float uv[2]; uint32_t xref; }
    assert!(size_of::<Vertex>() == 16 && align_of::<Vertex>() == 4);
    assert!(offset_of!(Vertex, atlasIndex) == 0);
    assert!(offset_of!(Vertex, uv) == 4);
    assert!(offset_of!(Vertex, xref) == 12);
    // struct Mesh { Chart *chartArray; uint32_t chartCount; uint32_t *indexArray;
    //               uint32_t indexCount; Vertex *vertexArray; uint32_t vertexCount; }
    assert!(size_of::<Mesh>() == 48 && align_of::<Mesh>() == 8);
    assert!(offset_of!(Mesh, chartArray) == 0);
    assert!(offset_of!(Mesh, chartCount) == 8);
    assert!(offset_of!(Mesh, indexArray) == 16);
    assert!(offset_of!(Mesh, indexCount) == 24);
    assert!(offset_of!(Mesh, vertexArray) == 32);
    assert!(offset_of!(Mesh, vertexCount) == 40);
    // struct Atlas { uint32_t width, height, atlasCount, chartCount, meshCount; Mesh *meshes;
    //                float *utilization; float texelsPerUnit; }
    assert!(size_of::<Atlas>() == 48 && align_of::<Atlas>() == 8);
    assert!(offset_of!(Atlas, width) == 0);
    assert!(offset_of!(Atlas, height) == 4);
    assert!(offset_of!(Atlas, atlasCount) == 8);
    assert!(offset_of!(Atlas, chartCount) == 12);
    assert!(offset_of!(Atlas, meshCount) == 16);
    assert!(offset_of!(Atlas, meshes) == 24);
    assert!(offset_of!(Atlas, utilization) == 32);
    assert!(offset_of!(Atlas, texelsPerUnit) == 40);
    // struct MeshDecl (see the header for the field list; pointers at multiples of 8).
    assert!(size_of::<MeshDecl>() == 80 && align_of::<MeshDecl>() == 8);
    assert!(offset_of!(MeshDecl, vertexCount) == 0);
    assert!(offset_of!(MeshDecl, vertexPositionData) == 8);
    assert!(offset_of!(MeshDecl, vertexPositionStride) == 16);
    assert!(offset_of!(MeshDecl, vertexNormalData) == 24);
    assert!(offset_of!(MeshDecl, vertexNormalStride) == 32);
    assert!(offset_of!(MeshDecl, vertexUvData) == 40);
    assert!(offset_of!(MeshDecl, vertexUvStride) == 48);
    assert!(offset_of!(MeshDecl, indexCount) == 52);
    assert!(offset_of!(MeshDecl, indexData) == 56);
    assert!(offset_of!(MeshDecl, indexOffset) == 64);
    assert!(offset_of!(MeshDecl, indexFormat) == 68);
    assert!(offset_of!(MeshDecl, faceIgnoreData) == 72);
    // struct ChartOptions { float ×8; uint32_t growFaceCount, maxIterations; } (passed by value)
    assert!(size_of::<ChartOptions>() == 40 && align_of::<ChartOptions>() == 4);
    assert!(offset_of!(ChartOptions, maxChartArea) == 0);
    assert!(offset_of!(ChartOptions, maxThreshold) == 28);
    assert!(offset_of!(ChartOptions, growFaceCount) == 32);
    assert!(offset_of!(ChartOptions, maxIterations) == 36);
    // struct PackOptions { int attempts; float texelsPerUnit; uint32_t resolution, maxChartSize;
    //                      bool blockAlign, conservative; uint32_t padding; } (passed by value)
    assert!(size_of::<PackOptions>() == 24 && align_of::<PackOptions>() == 4);
    assert!(offset_of!(PackOptions, attempts) == 0);
    assert!(offset_of!(PackOptions, texelsPerUnit) == 4);
    assert!(offset_of!(PackOptions, resolution) == 8);
    assert!(offset_of!(PackOptions, maxChartSize) == 12);
    assert!(offset_of!(PackOptions, blockAlign) == 16);
    assert!(offset_of!(PackOptions, conservative) == 17);
    assert!(offset_of!(PackOptions, padding) == 20);
    assert!(size_of::<c_int>() == 4 && size_of::<bool>() == 1);
};

#[cfg(test)]
mod tests {
    use super::array;

    #[test]
    fn arrays_from_xatlas_pointers() {
        let v = [7u32, 8, 9];
        // SAFETY: v outlives the slices; the null cases never dereference.
        unsafe {
            assert_eq!(array(v.as_ptr(), 3).unwrap(), &v[..]);
            assert_eq!(array(v.as_ptr(), 0).unwrap(), &[] as &[u32]);
            assert_eq!(array::<u32>(std::ptr::null(), 0).unwrap(), &[] as &[u32]);
            assert!(array::<u32>(std::ptr::null(), 2).is_err());
            assert!(array((v.as_ptr() as *const u8).add(1) as *const u32, 1).is_err());
        }
    }
}
