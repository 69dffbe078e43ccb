//! The studio's file sandbox: every path the API is given is relative to `--dir`, and no
//! path outside it can be read or written — `..`, absolute paths and symbolic links that
//! leave the directory are refused before any file is opened.

use crate::http::ApiError;
use std::path::{Component, Path, PathBuf};

/// The directory the studio may read and write (canonical, links resolved).
#[derive(Clone, Debug)]
pub struct Sandbox {
    root: PathBuf,
}

impl Sandbox {
    pub fn new(dir: &Path) -> Result<Sandbox, String> {
        let root = dir
            .canonicalize()
            .map_err(|e| format!("{}: cannot open directory: {e}", dir.display()))?;
        if !root.is_dir() {
            return Err(format!("{}: not a directory", dir.display()));
        }
        Ok(Sandbox { root })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `rel` as a path inside the sandbox: relative, no `..` or `.`, at most 255 bytes.
    fn join(&self, rel: &str) -> Result<PathBuf, ApiError> {
        let bad = |why: &str| ApiError::forbidden(format!("path '{rel}': {why}"));
        if rel.is_empty() {
            return Err(bad("empty"));
        }
        if rel.len() > 255 || rel.contains('\0') || rel.contains('\\') {
            return Err(bad("longer than 255 bytes or with NUL or backslash"));
        }
        let p = Path::new(rel);
        for c in p.components() {
            match c {
                Component::Normal(_) => {}
                Component::ParentDir => return Err(bad("`..` is not allowed")),
                Component::CurDir => return Err(bad("`.` is not allowed")),
                Component::RootDir | Component::Prefix(_) => {
                    return Err(bad("absolute paths are not allowed (relative to --dir)"))
                }
            }
        }
        Ok(self.root.join(p))
    }

    /// An existing file to read: its real location (links resolved) must be inside.
    pub fn read_path(&self, rel: &str) -> Result<PathBuf, ApiError> {
        let p = self.join(rel)?;
        let real = p
            .canonicalize()
            .map_err(|e| ApiError::not_found(format!("{rel}: {e}")))?;
        if !real.starts_with(&self.root) {
            return Err(ApiError::forbidden(format!(
                "path '{rel}': a link out of the studio's directory"
            )));
        }
        if !real.is_file() {
            return Err(ApiError::bad(format!("{rel}: not a regular file")));
        }
        Ok(real)
    }

    /// A file to write: its folder must exist inside, and the name must not be a link.
    pub fn write_path(&self, rel: &str) -> Result<PathBuf, ApiError> {
        let p = self.join(rel)?;
        let name = p
            .file_name()
            .ok_or_else(|| ApiError::bad(format!("{rel}: no file name")))?
            .to_owned();
        let parent = p.parent().unwrap_or(&self.root);
        let real_parent = parent
            .canonicalize()
            .map_err(|e| ApiError::not_found(format!("{rel}: folder: {e}")))?;
        if !real_parent.starts_with(&self.root) {
            return Err(ApiError::forbidden(format!(
                "path '{rel}': a link out of the studio's directory"
            )));
        }
        let target = real_parent.join(name);
        if let Ok(meta) = std::fs::symlink_metadata(&target) {
            if meta.file_type().is_symlink() {
                return Err(ApiError::forbidden(format!(
                    "path '{rel}': is a symbolic link (not written through)"
                )));
            }
            if !meta.is_file() {
                return Err(ApiError::bad(format!("{rel}: not a regular file")));
            }
        }
        Ok(target)
    }

    /// Read a file of at most `max` bytes.
    pub fn read(&self, rel: &str, max: usize) -> Result<Vec<u8>, ApiError> {
        use std::io::Read as _;
        let p = self.read_path(rel)?;
        let f = std::fs::File::open(&p).map_err(|e| ApiError::not_found(format!("{rel}: {e}")))?;
        let mut bytes = Vec::new();
        f.take(max as u64 + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| ApiError::bad(format!("{rel}: cannot read: {e}")))?;
        if bytes.len() > max {
            return Err(ApiError::too_large(format!(
                "{rel}: larger than the limit of {max} bytes"
            )));
        }
        Ok(bytes)
    }

    /// Write a whole file (through a temporary name in the same folder, then renamed, so
    /// a failed write leaves no half file).
    pub fn write(&self, rel: &str, bytes: &[u8]) -> Result<PathBuf, ApiError> {
        let p = self.write_path(rel)?;
        let tmp = p.with_file_name(format!(
            ".{}.studio-tmp",
            p.file_name().unwrap_or_default().to_string_lossy()
        ));
        std::fs::write(&tmp, bytes)
            .and_then(|_| std::fs::rename(&tmp, &p))
            .map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                ApiError::bad(format!("{rel}: cannot write: {e}"))
            })?;
        Ok(p)
    }

    /// Files under the root (two levels deep, at most `max`), relative, sorted; links
    /// that leave the root are left out.
    pub fn list(&self, max: usize) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![(self.root.clone(), 0)];
        while let Some((dir, depth)) = stack.pop() {
            let Ok(rd) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in rd.flatten() {
                if out.len() >= max {
                    break;
                }
                let p = e.path();
                let Ok(real) = p.canonicalize() else { continue };
                if !real.starts_with(&self.root) {
                    continue;
                }
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') {
                    continue;
                }
                if real.is_dir() && depth < 1 {
                    stack.push((p, depth + 1));
                } else if real.is_file() {
                    if let Ok(rel) = p.strip_prefix(&self.root) {
                        out.push(rel.to_string_lossy().into_owned());
                    }
                }
            }
        }
        out.sort();
        out
    }
}
