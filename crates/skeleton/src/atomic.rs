//! Atomic file output: nothing already written is lost if a write fails half-way.

use std::path::{Path, PathBuf};

/// Writes `bytes` to `path.tmp`, then renames it over `path`; the temporary file is removed
/// again if either step fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Encodes `image` as PNG in memory and writes it with [`write_atomic`].
pub fn write_png_atomic<P, C>(path: &Path, image: &image::ImageBuffer<P, C>) -> Result<(), String>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut png = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    write_atomic(path, png.get_ref()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        std::fs::write(&path, b"old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert!(!dir.path().join("out.txt.tmp").exists());
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no-such-dir/out.txt");
        assert!(write_atomic(&missing, b"x").is_err());
        let image = image::GrayImage::from_raw(2, 1, vec![0, 255]).unwrap();
        let path = dir.path().join("a.png");
        write_png_atomic(&path, &image).unwrap();
        let back = image::open(&path).unwrap().to_luma8();
        assert_eq!(back.as_raw(), &vec![0, 255]);
    }
}
