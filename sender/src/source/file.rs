//! `file:VIDEO.y4m`: frames from a Y4M file, through the protocol's reader.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use facecast_protocol::GrayFrame;
use facecast_protocol::y4m::Y4mReader;

use super::{Source, SourceError};

/// A Y4M file read frame by frame.
#[derive(Debug)]
pub struct FileSource {
    path: PathBuf,
    reader: Y4mReader<BufReader<File>>,
}

impl FileSource {
    /// Open a file and read its header.
    ///
    /// # Errors
    /// [`SourceError::Io`] when it cannot be opened, [`SourceError::Y4m`] when it is not
    /// Y4M we can read.
    pub fn open(path: &Path) -> Result<FileSource, SourceError> {
        let file = File::open(path).map_err(|source| SourceError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let reader = Y4mReader::new(BufReader::new(file)).map_err(|source| SourceError::Y4m {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(FileSource {
            path: path.to_path_buf(),
            reader,
        })
    }
}

impl Source for FileSource {
    fn next_frame(&mut self) -> Result<Option<GrayFrame>, SourceError> {
        self.reader.next_frame().map_err(|source| SourceError::Y4m {
            path: self.path.clone(),
            source,
        })
    }

    fn fps(&self) -> f64 {
        self.reader.header().fps()
    }

    fn size(&self) -> (usize, usize) {
        (self.reader.header().width, self.reader.header().height)
    }
}
