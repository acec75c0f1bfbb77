//! Base64 (RFC 4648, standard alphabet, `=` padding) for VTK's inline binary data.
//!
//! [`Base64Writer`] encodes a byte stream into a `Write` through a fixed buffer, so a
//! whole data array (its byte-count header and its values) is one contiguous base64
//! text, as VTK's XML readers expect for uncompressed inline data. [`decode`] is the
//! inverse; it decodes quad by quad, so it also accepts padding in the middle of the
//! text (writers that encode the header separately produce that).

use std::io::{self, Write};

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Characters buffered before they are handed to the underlying writer.
const OUT_CAPACITY: usize = 4096;

/// Streams bytes into base64 text written to `W`. Call [`Base64Writer::finish`] to
/// write the final (padded) quad; dropping the writer without it loses that quad.
pub struct Base64Writer<'w, W: Write + ?Sized> {
    inner: &'w mut W,
    pending: [u8; 3],
    num_pending: usize,
    out: [u8; OUT_CAPACITY],
    num_out: usize,
    num_bytes: u64,
}

impl<'w, W: Write + ?Sized> Base64Writer<'w, W> {
    /// An encoder writing into `inner`.
    pub fn new(inner: &'w mut W) -> Self {
        Base64Writer {
            inner,
            pending: [0; 3],
            num_pending: 0,
            out: [0; OUT_CAPACITY],
            num_out: 0,
            num_bytes: 0,
        }
    }

    /// Encodes `bytes`.
    pub fn write_bytes(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.num_bytes += bytes.len() as u64;
        for &b in bytes {
            self.pending[self.num_pending] = b;
            self.num_pending += 1;
            if self.num_pending == 3 {
                self.emit_quad(3)?;
            }
        }
        Ok(())
    }

    /// Number of bytes encoded so far.
    pub fn num_bytes(&self) -> u64 {
        self.num_bytes
    }

    /// Writes the last, padded quad (if any) and flushes the buffer to the writer.
    pub fn finish(mut self) -> io::Result<()> {
        if self.num_pending > 0 {
            let n = self.num_pending;
            self.pending[n..].fill(0);
            self.emit_quad(n)?;
        }
        self.inner.write_all(&self.out[..self.num_out])
    }

    /// Encodes the `n` (1..=3) pending bytes as one quad.
    fn emit_quad(&mut self, n: usize) -> io::Result<()> {
        if self.num_out + 4 > OUT_CAPACITY {
            self.inner.write_all(&self.out[..self.num_out])?;
            self.num_out = 0;
        }
        let [a, b, c] = self.pending;
        let quad = [
            ALPHABET[(a >> 2) as usize],
            ALPHABET[(((a & 0x03) << 4) | (b >> 4)) as usize],
            if n > 1 {
                ALPHABET[(((b & 0x0f) << 2) | (c >> 6)) as usize]
            } else {
                b'='
            },
            if n > 2 {
                ALPHABET[(c & 0x3f) as usize]
            } else {
                b'='
            },
        ];
        self.out[self.num_out..self.num_out + 4].copy_from_slice(&quad);
        self.num_out += 4;
        self.num_pending = 0;
        Ok(())
    }
}

/// Why a text is not valid base64.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Base64Error {
    /// A character outside the alphabet (and not whitespace or padding).
    #[error("invalid base64 character {0:?} at byte {1}")]
    InvalidCharacter(char, usize),
    /// The number of significant characters is not a multiple of four.
    #[error("base64 text ends inside a quad")]
    Truncated,
    /// Padding in the first two places of a quad, or a character after padding.
    #[error("misplaced base64 padding in the quad ending at byte {0}")]
    BadPadding(usize),
}

/// Decodes base64 text, skipping ASCII whitespace.
pub fn decode(text: &str) -> Result<Vec<u8>, Base64Error> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut quad = [0u8; 4];
    let mut at = [0usize; 4];
    let mut num = 0;
    for (pos, ch) in text.bytes().enumerate() {
        if ch.is_ascii_whitespace() {
            continue;
        }
        quad[num] = ch;
        at[num] = pos;
        num += 1;
        if num < 4 {
            continue;
        }
        num = 0;
        let mut values = [0u8; 4];
        let mut significant = 4;
        for (k, &q) in quad.iter().enumerate() {
            if q == b'=' {
                if k < 2 {
                    return Err(Base64Error::BadPadding(pos));
                }
                significant = significant.min(k);
            } else if significant < 4 {
                return Err(Base64Error::BadPadding(pos));
            } else {
                values[k] = sextet(q).ok_or(Base64Error::InvalidCharacter(q as char, at[k]))?;
            }
        }
        let bytes = [
            (values[0] << 2) | (values[1] >> 4),
            (values[1] << 4) | (values[2] >> 2),
            (values[2] << 6) | values[3],
        ];
        out.extend_from_slice(&bytes[..significant - 1]);
    }
    if num != 0 {
        return Err(Base64Error::Truncated);
    }
    Ok(out)
}

fn sextet(c: u8) -> Option<u8> {
    match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encode(bytes: &[u8]) -> String {
        let mut out = Vec::new();
        let mut w = Base64Writer::new(&mut out);
        // Split the input so that quads straddle calls.
        let (a, b) = bytes.split_at(bytes.len() / 2);
        w.write_bytes(a).unwrap();
        w.write_bytes(b).unwrap();
        w.finish().unwrap();
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn rfc4648_test_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, coded) in cases {
            assert_eq!(encode(plain.as_bytes()), coded);
            assert_eq!(decode(coded).unwrap(), plain.as_bytes());
        }
    }

    #[test]
    fn round_trip_of_every_byte_value_across_the_buffer_boundary() {
        let bytes: Vec<u8> = (0..3 * OUT_CAPACITY + 7)
            .map(|i| (i * 37 % 256) as u8)
            .collect();
        let text = encode(&bytes);
        assert_eq!(text.len(), bytes.len().div_ceil(3) * 4);
        assert_eq!(decode(&text).unwrap(), bytes);
    }

    #[test]
    fn decodes_separately_padded_header_and_whitespace() {
        // "f" then "oo" encoded separately, with a line break between.
        assert_eq!(decode("Zg==\n b28=").unwrap(), b"foo");
    }

    #[test]
    fn rejects_malformed_text() {
        assert_eq!(decode("Zm9"), Err(Base64Error::Truncated));
        assert!(matches!(
            decode("Zm!v"),
            Err(Base64Error::InvalidCharacter('!', 2))
        ));
        assert!(matches!(decode("Z=9v"), Err(Base64Error::BadPadding(_))));
        assert!(matches!(decode("Zg=v"), Err(Base64Error::BadPadding(_))));
    }
}
