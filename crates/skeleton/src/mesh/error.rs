use crate::SkeletonError;

/// Everything that can go wrong reading or writing glTF. `file` names the source.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: cannot write: {source}")]
    Write {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: GLB container: {message}")]
    Glb { file: String, message: String },
    #[error("{file}: JSON: {message}")]
    Json { file: String, message: String },
    #[error("{file}: invalid glTF at {path}: {message}")]
    Validation {
        file: String,
        path: String,
        message: String,
    },
    #[error("{file}: scene {scene} does not exist (the file has {scene_count} scenes)")]
    UnresolvedScene {
        file: String,
        scene: usize,
        scene_count: usize,
    },
    #[error("{file}: node {node} is its own ancestor (the node tree has a cycle)")]
    NodeCycle { file: String, node: usize },
    #[error("{file}: node {node} has two parents ({first} and {second})")]
    NodeTwoParents {
        file: String,
        node: usize,
        first: usize,
        second: usize,
    },
    #[error("{file}: buffer: {message}")]
    Buffer { file: String, message: String },
    #[error("{file}: accessor {accessor} ({role}): {message}")]
    Accessor {
        file: String,
        accessor: usize,
        role: &'static str,
        message: String,
    },
    #[error(
        "{file}: accessor {accessor} ({role}) value {value} at element {element} ≥ {limit_name} {limit}"
    )]
    IndexOutOfRange {
        file: String,
        accessor: usize,
        role: &'static str,
        value: u64,
        element: usize,
        limit_name: &'static str,
        limit: usize,
    },
    #[error("{file}: accessor {accessor} ({role}) has a non-finite value at element {element}")]
    NonFinite {
        file: String,
        accessor: usize,
        role: &'static str,
        element: usize,
    },
    #[error("{file}: accessor {accessor} ({role}) has {count} elements, expected {expected}")]
    CountMismatch {
        file: String,
        accessor: usize,
        role: &'static str,
        count: usize,
        expected: usize,
    },
    #[error("{file}: mesh {mesh} primitive {primitive}: {message}")]
    Primitive {
        file: String,
        mesh: usize,
        primitive: usize,
        message: String,
    },
    #[error("{file}: no node of the scene has both a mesh and a skin")]
    NoSkin { file: String },
    #[error("{file}: skin {skin}: {message}")]
    Skin {
        file: String,
        skin: usize,
        message: String,
    },
    #[error("{file}: skeleton from the skin: {source}")]
    Skeleton { file: String, source: SkeletonError },
    #[error("{file}: cannot export: {message}")]
    Export { file: String, message: String },
}
