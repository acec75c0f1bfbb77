//! Base64 (RFC 4648, standard alphabet, `=` padding) for VTK's inline binary data,
//! on the `base64` crate's standard engine.
//!
//! [`Base64Writer`] encodes a byte stream into a `Write` through a fixed buffer, so a
//! whole data array (its byte-count header and its values) is one contiguous base64
//! text, as VTK's XML readers expect for uncompressed inline data. [`decode`] is the
//! inverse; it skips ASCII whitespace and decodes up to each padded quad separately,
//! so it also accepts padding in the middle of the text (writers that encode the
//! header separately produce that).

use base64::alphabet;
use base64::engine::general_purpose::{GeneralPurpose, GeneralPurposeConfig, STANDARD};
use base64::engine::Engine as _;
use base64::{DecodeError, DecodeSliceError};
use std::borrow::Cow;
use std::io::{self, Write};

/// Input bytes buffered before they are encoded: a multiple of 3, so every full
/// buffer encodes to whole quads without padding (4096 characters).
const IN_CAPACITY: usize = 3 * 1024;

/// Characters one full input buffer encodes to.
const OUT_CAPACITY: usize = IN_CAPACITY / 3 * 4;

/// Streams bytes into base64 text written to `W`. Call [`Base64Writer::finish`] to
/// write the final (padded) quad; dropping the writer without it loses the bytes
/// still buffered.
pub struct Base64Writer<'w, W: Write + ?Sized> {
    inner: &'w mut W,
    input: [u8; IN_CAPACITY],
    num_input: usize,
    out: [u8; OUT_CAPACITY],
    num_bytes: u64,
}

impl<'w, W: Write + ?Sized> Base64Writer<'w, W> {
    /// An encoder writing into `inner`.
    pub fn new(inner: &'w mut W) -> Self {
        Base64Writer {
            inner,
            input: [0; IN_CAPACITY],
            num_input: 0,
            out: [0; OUT_CAPACITY],
            num_bytes: 0,
        }
    }

    /// Encodes `bytes`.
    pub fn write_bytes(&mut self, mut bytes: &[u8]) -> io::Result<()> {
        self.num_bytes += bytes.len() as u64;
        while !bytes.is_empty() {
            let n = bytes.len().min(IN_CAPACITY - self.num_input);
            self.input[self.num_input..self.num_input + n].copy_from_slice(&bytes[..n]);
            self.num_input += n;
            bytes = &bytes[n..];
            if self.num_input == IN_CAPACITY {
                self.emit()?;
            }
        }
        Ok(())
    }

    /// Number of bytes encoded so far.
    pub fn num_bytes(&self) -> u64 {
        self.num_bytes
    }

    /// Encodes what is buffered, with the final padding, and writes it.
    pub fn finish(mut self) -> io::Result<()> {
        self.emit()
    }

    /// Encodes the buffered input (padded only if it is not a multiple of 3, which
    /// happens only at [`Self::finish`]) and writes it to the inner writer.
    fn emit(&mut self) -> io::Result<()> {
        let n = STANDARD
            .encode_slice(&self.input[..self.num_input], &mut self.out)
            .expect("the output buffer holds a full input buffer's encoding");
        self.num_input = 0;
        self.inner.write_all(&self.out[..n])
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

/// The standard engine, lenient about non-zero trailing bits in the last quad (as
/// RFC 4648 allows decoders to be), for reading.
const DECODER: GeneralPurpose = GeneralPurpose::new(
    &alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_allow_trailing_bits(true),
);

/// Decodes base64 text, skipping ASCII whitespace.
pub fn decode(text: &str) -> Result<Vec<u8>, Base64Error> {
    let chars: Cow<'_, [u8]> = if text.bytes().any(|c| c.is_ascii_whitespace()) {
        text.bytes().filter(|c| !c.is_ascii_whitespace()).collect()
    } else {
        text.as_bytes().into()
    };
    // Where the `k`-th significant character stands in `text` (for messages only).
    let at = |k: usize| {
        text.bytes()
            .enumerate()
            .filter(|(_, c)| !c.is_ascii_whitespace())
            .nth(k)
            .map_or(text.len(), |(pos, _)| pos)
    };
    if chars.len() % 4 != 0 {
        return Err(Base64Error::Truncated);
    }
    let mut out = vec![0u8; chars.len() / 4 * 3];
    let mut num_out = 0;
    // Runs of quads, each ending at a padded quad or at the end of the text, are
    // decoded one by one; padding may only end a quad.
    let mut start = 0;
    for end in (4..=chars.len()).step_by(4) {
        let quad = &chars[end - 4..end];
        let padding = quad.iter().position(|&c| c == b'=');
        if let Some(k) = padding {
            if k < 2 || quad[k..].iter().any(|&c| c != b'=') {
                return Err(Base64Error::BadPadding(at(end - 1)));
            }
        }
        if padding.is_none() && end < chars.len() {
            continue;
        }
        num_out += DECODER
            .decode_slice(&chars[start..end], &mut out[num_out..])
            .map_err(|e| match e {
                DecodeSliceError::DecodeError(DecodeError::InvalidByte(i, c)) => {
                    Base64Error::InvalidCharacter(c as char, at(start + i))
                }
                // Whole quads whose padding was checked above, trailing bits allowed:
                // nothing else can go wrong, short of the engine disagreeing with that.
                _ => Base64Error::BadPadding(at(end - 1)),
            })?;
        start = end;
    }
    out.truncate(num_out);
    Ok(out)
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
    fn writes_of_any_size_give_one_stream() {
        let bytes: Vec<u8> = (0..2 * IN_CAPACITY + 5)
            .map(|i| (i * 11 % 256) as u8)
            .collect();
        let whole = encode(&bytes);
        for chunk in [1, 2, 7, 8, IN_CAPACITY - 1, IN_CAPACITY + 1] {
            let mut out = Vec::new();
            let mut w = Base64Writer::new(&mut out);
            for piece in bytes.chunks(chunk) {
                w.write_bytes(piece).unwrap();
            }
            assert_eq!(w.num_bytes(), bytes.len() as u64);
            w.finish().unwrap();
            assert_eq!(String::from_utf8(out).unwrap(), whole, "chunks of {chunk}");
        }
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
        assert!(matches!(
            decode("Zg==\n Zm!v"),
            Err(Base64Error::InvalidCharacter('!', 8))
        ));
        assert!(matches!(decode("Z=9v"), Err(Base64Error::BadPadding(_))));
        assert!(matches!(decode("Zg=v"), Err(Base64Error::BadPadding(_))));
        // Non-zero trailing bits are accepted, as before.
        assert_eq!(decode("Zh==").unwrap(), b"f");
    }
}
