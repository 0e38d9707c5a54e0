//! Triangle geometry of one glTF mesh (all its primitives concatenated), with every index checked.

use super::GltfError;
use super::accessor::{self, Values};
use glam::Vec3;
use gltf::Semantic;
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

/// Vertex data of one mesh; `joints` index the skin's `joints` array (file order).
pub(crate) struct Geometry {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<[f32; 4]>,
}

fn vec3s(values: &Values) -> Vec<Vec3> {
    values
        .rows()
        .map(|r| Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32))
        .collect()
}

fn attribute<'a>(
    primitive: &gltf::Primitive<'a>,
    semantic: Semantic,
) -> Option<gltf::Accessor<'a>> {
    primitive.get(&semantic)
}

/// Reads mesh `mesh`; with `skin_joints = Some(n)` also JOINTS_0/WEIGHTS_0, checked against `n`.
pub(crate) fn read_mesh(
    file: &str,
    mesh: &gltf::Mesh,
    buffers: &[gltf::buffer::Data],
    skin_joints: Option<usize>,
) -> Result<Geometry, GltfError> {
    let mut out = Geometry {
        positions: Vec::new(),
        normals: Vec::new(),
        indices: Vec::new(),
        joints: Vec::new(),
        weights: Vec::new(),
    };
    let mut all_normals = true;
    for primitive in mesh.primitives() {
        let perr = |message: String| GltfError::Primitive {
            file: file.to_string(),
            mesh: mesh.index(),
            primitive: primitive.index(),
            message,
        };
        if primitive.mode() != Mode::Triangles {
            return Err(perr(format!(
                "mode {:?}, only triangles are supported",
                primitive.mode()
            )));
        }
        let position = attribute(&primitive, Semantic::Positions)
            .ok_or_else(|| perr("has no POSITION attribute".into()))?;
        let pos = accessor::read(
            file,
            &position,
            "POSITION",
            &[Dimensions::Vec3],
            &[DataType::F32],
            buffers,
        )?;
        accessor::check_finite(file, &pos, "POSITION")?;
        let vertex_count = pos.count();
        let base = out.positions.len();
        if base + vertex_count > u32::MAX as usize {
            return Err(perr("more than 2^32 vertices".into()));
        }
        out.positions.extend(vec3s(&pos));

        match attribute(&primitive, Semantic::Normals) {
            Some(a) => {
                let n = accessor::read(
                    file,
                    &a,
                    "NORMAL",
                    &[Dimensions::Vec3],
                    &[DataType::F32],
                    buffers,
                )?;
                accessor::check_finite(file, &n, "NORMAL")?;
                accessor::check_count(file, &n, "NORMAL", vertex_count)?;
                out.normals.extend(vec3s(&n));
            }
            None => {
                all_normals = false;
                out.normals
                    .extend(std::iter::repeat_n(Vec3::ZERO, vertex_count));
            }
        }

        match primitive.indices() {
            Some(a) => {
                let idx = accessor::read(
                    file,
                    &a,
                    "indices",
                    &[Dimensions::Scalar],
                    &[DataType::U8, DataType::U16, DataType::U32],
                    buffers,
                )?;
                accessor::check_below(file, &idx, "indices", "vertex count", vertex_count)?;
                if idx.count() % 3 != 0 {
                    return Err(perr(format!(
                        "{} indices is not a multiple of 3",
                        idx.count()
                    )));
                }
                out.indices
                    .extend(idx.data.iter().map(|&i| i as u32 + base as u32));
            }
            None => {
                if vertex_count % 3 != 0 {
                    return Err(perr(format!(
                        "{vertex_count} unindexed vertices is not a multiple of 3"
                    )));
                }
                out.indices
                    .extend((0..vertex_count as u32).map(|i| i + base as u32));
            }
        }

        if let Some(joint_count) = skin_joints {
            let ja = attribute(&primitive, Semantic::Joints(0))
                .ok_or_else(|| perr("skinned mesh has no JOINTS_0 attribute".into()))?;
            let wa = attribute(&primitive, Semantic::Weights(0))
                .ok_or_else(|| perr("skinned mesh has no WEIGHTS_0 attribute".into()))?;
            let j = accessor::read(
                file,
                &ja,
                "JOINTS_0",
                &[Dimensions::Vec4],
                &[DataType::U8, DataType::U16],
                buffers,
            )?;
            accessor::check_count(file, &j, "JOINTS_0", vertex_count)?;
            accessor::check_below(file, &j, "JOINTS_0", "joint count", joint_count)?;
            let w = accessor::read(
                file,
                &wa,
                "WEIGHTS_0",
                &[Dimensions::Vec4],
                &[DataType::F32, DataType::U8, DataType::U16],
                buffers,
            )?;
            accessor::check_count(file, &w, "WEIGHTS_0", vertex_count)?;
            accessor::check_finite(file, &w, "WEIGHTS_0")?;
            if let Some(i) = w.data.iter().position(|&v| v < 0.0) {
                return Err(GltfError::Accessor {
                    file: file.to_string(),
                    accessor: w.index,
                    role: "WEIGHTS_0",
                    message: format!("negative weight at element {}", i / 4),
                });
            }
            out.joints.extend(
                j.rows()
                    .map(|r| [r[0] as u16, r[1] as u16, r[2] as u16, r[3] as u16]),
            );
            out.weights.extend(
                w.rows()
                    .map(|r| [r[0] as f32, r[1] as f32, r[2] as f32, r[3] as f32]),
            );
        }
    }
    if !all_normals {
        out.normals = vertex_normals(&out.positions, &out.indices);
    }
    Ok(out)
}

/// Area-weighted smooth vertex normals of a triangle list (indices out of range are skipped).
pub fn vertex_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        let (Some(&pa), Some(&pb), Some(&pc)) =
            (positions.get(a), positions.get(b), positions.get(c))
        else {
            continue;
        };
        let n = (pb - pa).cross(pc - pa);
        for v in [a, b, c] {
            if let Some(slot) = normals.get_mut(v) {
                *slot += n;
            }
        }
    }
    normals.iter().map(|n| n.normalize_or_zero()).collect()
}
