//! The CDR serialisation ROS 2 messages travel in (OMG XCDR1, little endian), as
//! rosbag2 stores them: a 4-byte encapsulation header, then each field aligned to
//! its own size counted from the end of that header. Strings are a `u32` length
//! that counts a trailing NUL, then the bytes and the NUL; sequences a `u32` count,
//! then the elements.

/// Appends one CDR message to a buffer the caller owns (cleared first, so a
/// preallocated buffer is reused without allocating once it is large enough).
pub(crate) struct Cdr<'a> {
    buf: &'a mut Vec<u8>,
}

/// The encapsulation header of little-endian plain CDR (`CDR_LE`).
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

impl<'a> Cdr<'a> {
    pub(crate) fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&CDR_LE);
        Self { buf }
    }

    fn align(&mut self, size: usize) {
        let offset = self.buf.len() - CDR_LE.len();
        let pad = (size - offset % size) % size;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    pub(crate) fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub(crate) fn bool(&mut self, v: bool) -> &mut Self {
        self.u8(u8::from(v))
    }

    pub(crate) fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub(crate) fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub(crate) fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub(crate) fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub(crate) fn f64s(&mut self, v: &[f64]) -> &mut Self {
        self.len(v.len());
        for &x in v {
            self.f64(x);
        }
        self
    }

    pub(crate) fn string(&mut self, s: &str) -> &mut Self {
        self.len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// A sequence's element count (the elements follow).
    pub(crate) fn len(&mut self, n: usize) -> &mut Self {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_align_to_their_size_after_the_encapsulation_header() {
        let mut buf = Vec::new();
        Cdr::new(&mut buf).u8(7).f64(1.5).string("ab").i32(-2);
        let mut want = vec![0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        want.extend_from_slice(&1.5f64.to_le_bytes());
        want.extend_from_slice(&[3, 0, 0, 0, b'a', b'b', 0, 0]);
        want.extend_from_slice(&(-2i32).to_le_bytes());
        assert_eq!(buf, want);
    }
}
