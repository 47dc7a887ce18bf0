//! Tag families: the codes and layout of tag36h11, the texture the renderer draws and the
//! detector decodes.

use crate::error::{Result, TagError};
use crate::tag36h11;

/// A supported AprilTag family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum TagFamily {
    /// 36-bit codes, minimum Hamming distance 11, 587 tags: a 10 × 10 grid of cells, the outer
    /// ring white, the next black, a 6 × 6 data field inside. The tag's size is the black
    /// square's edge, 8 cells.
    #[serde(rename = "tag36h11")]
    Tag36h11,
}

impl TagFamily {
    /// The family's name in the AprilTag library.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Tag36h11 => "tag36h11",
        }
    }

    /// The number of tags.
    #[must_use]
    pub fn count(self) -> usize {
        match self {
            Self::Tag36h11 => tag36h11::CODES.len(),
        }
    }

    /// Cells across the black square (the tag's size).
    #[must_use]
    pub fn width_at_border(self) -> u32 {
        8
    }

    /// Cells across the whole tag with its white ring.
    #[must_use]
    pub fn total_width(self) -> u32 {
        10
    }

    /// Checks a tag ID.
    ///
    /// # Errors
    /// [`TagError::UnknownTag`] outside the family.
    pub fn check(self, id: u32) -> Result<()> {
        if (id as usize) < self.count() {
            Ok(())
        } else {
            Err(TagError::UnknownTag {
                id,
                family: self.name(),
                count: self.count(),
            })
        }
    }

    /// The tag's image, `total_width²` cells row-major from the top-left of the upright tag,
    /// `true` for white: the AprilRobotics library's `apriltag_to_image`.
    ///
    /// # Errors
    /// [`TagError::UnknownTag`] outside the family.
    pub fn bitmap(self, id: u32) -> Result<Vec<bool>> {
        self.check(id)?;
        let n = self.total_width() as usize;
        let mut cells = vec![false; n * n];
        for i in 0..n {
            cells[i] = true;
            cells[(n - 1) * n + i] = true;
            cells[i * n] = true;
            cells[i * n + n - 1] = true;
        }
        let code = tag36h11::CODES[id as usize];
        for i in 0..36 {
            if code & (1u64 << (35 - i)) != 0 {
                let x = usize::from(tag36h11::BIT_X[i]) + 1;
                let y = usize::from(tag36h11::BIT_Y[i]) + 1;
                cells[y * n + x] = true;
            }
        }
        Ok(cells)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bitmap_has_white_ring_and_black_border() {
        let b = TagFamily::Tag36h11.bitmap(0).unwrap();
        for i in 0..10 {
            assert!(b[i] && b[90 + i] && b[i * 10] && b[i * 10 + 9]);
        }
        for i in 1..9 {
            assert!(!b[10 + i] && !b[80 + i] && !b[i * 10 + 1] && !b[i * 10 + 8]);
        }
        // Distinct tags differ.
        assert_ne!(b, TagFamily::Tag36h11.bitmap(1).unwrap());
        assert!(matches!(
            TagFamily::Tag36h11.bitmap(587),
            Err(TagError::UnknownTag { id: 587, .. })
        ));
    }
}
