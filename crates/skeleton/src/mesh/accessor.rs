//! Bounds-checked reading of glTF accessors from loaded buffers (no panics on bad files).

use super::GltfError;
use gltf::accessor::{DataType, Dimensions};

/// Flattened accessor values (`count * components` of them) as `f64`.
pub(crate) struct Values {
    pub data: Vec<f64>,
    pub components: usize,
    pub index: usize,
}

impl Values {
    pub fn count(&self) -> usize {
        self.data.len().checked_div(self.components).unwrap_or(0)
    }

    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(self.components.max(1))
    }
}

fn components(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 | Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn decode(bytes: &[u8], t: DataType, normalized: bool) -> f64 {
    let b = |i: usize| bytes.get(i).copied().unwrap_or(0);
    match t {
        DataType::I8 => {
            let v = f64::from(b(0) as i8);
            if normalized { (v / 127.0).max(-1.0) } else { v }
        }
        DataType::U8 => {
            let v = f64::from(b(0));
            if normalized { v / 255.0 } else { v }
        }
        DataType::I16 => {
            let v = f64::from(i16::from_le_bytes([b(0), b(1)]));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U16 => {
            let v = f64::from(u16::from_le_bytes([b(0), b(1)]));
            if normalized { v / 65535.0 } else { v }
        }
        DataType::U32 => f64::from(u32::from_le_bytes([b(0), b(1), b(2), b(3)])),
        DataType::F32 => f64::from(f32::from_le_bytes([b(0), b(1), b(2), b(3)])),
    }
}

/// Reads accessor `accessor` (used as `role`), checking its type against `allowed` and every
/// byte range against the view and buffer.
pub(crate) fn read(
    file: &str,
    accessor: &gltf::Accessor,
    role: &'static str,
    allowed_dims: &[Dimensions],
    allowed_types: &[DataType],
    buffers: &[gltf::buffer::Data],
) -> Result<Values, GltfError> {
    let index = accessor.index();
    let err = |message: String| GltfError::Accessor {
        file: file.to_string(),
        accessor: index,
        role,
        message,
    };
    let dims = accessor.dimensions();
    let data_type = accessor.data_type();
    if !allowed_dims.contains(&dims) {
        return Err(err(format!(
            "type {dims:?}, expected one of {allowed_dims:?}"
        )));
    }
    if !allowed_types.contains(&data_type) {
        return Err(err(format!(
            "component type {data_type:?}, expected one of {allowed_types:?}"
        )));
    }
    if accessor.sparse().is_some() {
        return Err(err("sparse accessors are not supported".into()));
    }
    let view = accessor
        .view()
        .ok_or_else(|| err("has no bufferView (all-zero accessors are not supported)".into()))?;
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| err(format!("buffer {} was not loaded", view.buffer().index())))?;
    let n = components(dims);
    let size = component_size(data_type);
    let element_size = n * size;
    let stride = view.stride().unwrap_or(element_size);
    if stride < element_size {
        return Err(err(format!(
            "bufferView {} stride {stride} < element size {element_size}",
            view.index()
        )));
    }
    let count = accessor.count();
    let view_start = view.offset();
    let view_end = view_start
        .checked_add(view.length())
        .filter(|&e| e <= buffer.len())
        .ok_or_else(|| {
            err(format!(
                "bufferView {} (offset {view_start}, length {}) exceeds buffer {} of {} bytes",
                view.index(),
                view.length(),
                view.buffer().index(),
                buffer.len()
            ))
        })?;
    if count == 0 {
        return Ok(Values {
            data: Vec::new(),
            components: n,
            index,
        });
    }
    let needed = (count - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(element_size))
        .and_then(|v| v.checked_add(accessor.offset()));
    let last = needed
        .and_then(|v| v.checked_add(view_start))
        .filter(|&e| e <= view_end)
        .ok_or_else(|| {
            err(format!(
                "{count} elements at offset {} (stride {stride}) exceed bufferView {} of {} bytes",
                accessor.offset(),
                view.index(),
                view.length()
            ))
        })?;
    let bytes = buffer
        .get(view_start + accessor.offset()..last)
        .unwrap_or(&[]);
    let mut data = Vec::with_capacity(count * n);
    for element in 0..count {
        let base = element * stride;
        for c in 0..n {
            let at = base + c * size;
            let raw = bytes.get(at..at + size).unwrap_or(&[]);
            data.push(decode(raw, data_type, accessor.normalized()));
        }
    }
    Ok(Values {
        data,
        components: n,
        index,
    })
}

/// Fails on the first non-finite value.
pub(crate) fn check_finite(
    file: &str,
    values: &Values,
    role: &'static str,
) -> Result<(), GltfError> {
    match values.data.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(GltfError::NonFinite {
            file: file.to_string(),
            accessor: values.index,
            role,
            element: i / values.components.max(1),
        }),
        None => Ok(()),
    }
}

/// Fails on the first value ≥ `limit`.
pub(crate) fn check_below(
    file: &str,
    values: &Values,
    role: &'static str,
    limit_name: &'static str,
    limit: usize,
) -> Result<(), GltfError> {
    match values.data.iter().position(|&v| v >= limit as f64) {
        Some(i) => Err(GltfError::IndexOutOfRange {
            file: file.to_string(),
            accessor: values.index,
            role,
            value: values.data.get(i).copied().unwrap_or(0.0) as u64,
            element: i / values.components.max(1),
            limit_name,
            limit,
        }),
        None => Ok(()),
    }
}

/// Fails unless the accessor has `expected` elements.
pub(crate) fn check_count(
    file: &str,
    values: &Values,
    role: &'static str,
    expected: usize,
) -> Result<(), GltfError> {
    if values.count() == expected {
        Ok(())
    } else {
        Err(GltfError::CountMismatch {
            file: file.to_string(),
            accessor: values.index,
            role,
            count: values.count(),
            expected,
        })
    }
}
