//! Minimal `.npy` (NumPy format v1/v2/v3) reader and writer for int8, uint8 and float32 arrays
//! in C order: the exchange format between `nanou run`, the Python oracles and users.

use std::path::Path;

use thiserror::Error;

/// Element types the project exchanges.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NpyDType {
    /// `|i1`
    Int8,
    /// `|u1`
    UInt8,
    /// `<f4`
    Float32,
}

impl NpyDType {
    fn descr(self) -> &'static str {
        match self {
            NpyDType::Int8 => "|i1",
            NpyDType::UInt8 => "|u1",
            NpyDType::Float32 => "<f4",
        }
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        if self == NpyDType::Float32 { 4 } else { 1 }
    }
}

/// A dense C-order array with raw little-endian element bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    /// Element type.
    pub dtype: NpyDType,
    /// Dimensions.
    pub shape: Vec<usize>,
    /// `shape.product() * dtype.size()` bytes.
    pub data: Vec<u8>,
}

/// What can be wrong with a `.npy` file.
#[derive(Debug, Error)]
pub enum NpyError {
    /// I/O failed.
    #[error("{path}: {error}")]
    Io { path: String, error: std::io::Error },
    /// The file is not a `.npy` this reader accepts.
    #[error("{path}: {reason}")]
    Format { path: String, reason: String },
}

impl NpyArray {
    /// An int8 array.
    pub fn from_i8(shape: Vec<usize>, values: &[i8]) -> Self {
        Self {
            dtype: NpyDType::Int8,
            shape,
            data: values.iter().map(|&v| v as u8).collect(),
        }
    }

    /// The elements as int8 (requires dtype int8).
    pub fn as_i8(&self) -> Option<Vec<i8>> {
        (self.dtype == NpyDType::Int8).then(|| self.data.iter().map(|&b| b as i8).collect())
    }

    /// The elements as int8 without copying them (requires dtype int8; else the array comes
    /// back): a batch of inputs can be as large as the memory.
    pub fn into_i8(self) -> Result<Vec<i8>, Self> {
        if self.dtype != NpyDType::Int8 {
            return Err(self);
        }
        let mut data = std::mem::ManuallyDrop::new(self.data);
        // SAFETY: i8 and u8 have the same size, alignment and validity, so the allocation
        // (pointer, length, capacity) is a valid Vec<i8>; `data` is never dropped as Vec<u8>.
        Ok(unsafe { Vec::from_raw_parts(data.as_mut_ptr().cast::<i8>(), data.len(), data.capacity()) })
    }

    /// `.npy` bytes of an int8 array of `shape` (`values.len()` elements), copying `values`
    /// once, straight after the header.
    pub fn i8_file_bytes(shape: &[usize], values: &[i8]) -> Vec<u8> {
        let mut out = header_bytes(NpyDType::Int8, shape, values.len());
        // SAFETY: i8 and u8 have the same size, alignment and validity.
        out.extend_from_slice(unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<u8>(), values.len()) });
        out
    }

    /// The elements as f32 (requires dtype float32).
    pub fn as_f32(&self) -> Option<Vec<f32>> {
        (self.dtype == NpyDType::Float32).then(|| {
            self.data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the array holds no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Serialises to `.npy` v1.0 bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = header_bytes(self.dtype, &self.shape, self.data.len());
        out.extend_from_slice(&self.data);
        out
    }

    /// Parses `.npy` bytes; `path` only names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: &str) -> Result<Self, NpyError> {
        let (dtype, shape, start) = Self::parse(bytes, path)?;
        Ok(Self {
            dtype,
            shape,
            data: bytes[start..].to_vec(),
        })
    }

    /// [`Self::from_bytes`] keeping the file's buffer (the header is cut off in place).
    pub fn from_vec(mut bytes: Vec<u8>, path: &str) -> Result<Self, NpyError> {
        let (dtype, shape, start) = Self::parse(&bytes, path)?;
        bytes.drain(..start);
        Ok(Self { dtype, shape, data: bytes })
    }

    /// The dtype, the shape and where the data starts in `.npy` bytes, checked against the size.
    fn parse(bytes: &[u8], path: &str) -> Result<(NpyDType, Vec<usize>, usize), NpyError> {
        let fail = |reason: String| NpyError::Format {
            path: path.to_string(),
            reason,
        };
        if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
            return Err(fail("not a .npy file (bad magic)".into()));
        }
        let (hlen, start): (usize, usize) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            v => return Err(fail(format!("unsupported .npy version {v}"))),
        };
        let header = start
            .checked_add(hlen)
            .and_then(|end| bytes.get(start..end))
            .ok_or_else(|| fail("truncated header".into()))?;
        let header = std::str::from_utf8(header).map_err(|_| fail("header is not UTF-8".into()))?;
        let h = Header::parse(header).map_err(|e| fail(format!("bad header: {e}")))?;
        let dtype = match h.descr.as_str() {
            "|i1" | "i1" | "<i1" => NpyDType::Int8,
            "|u1" | "u1" | "<u1" => NpyDType::UInt8,
            "<f4" => NpyDType::Float32,
            other => {
                return Err(fail(format!(
                    "dtype {other} is not supported (int8, uint8 or little-endian float32)"
                )));
            }
        };
        if h.fortran_order {
            return Err(fail(
                "Fortran-order arrays are not supported; save with C order".into(),
            ));
        }
        let shape = h.shape;
        let data = &bytes[start + hlen..];
        // Checked: a wrapped product could match a small file and pass for another shape.
        let want = shape
            .iter()
            .try_fold(dtype.size(), |n, &d| n.checked_mul(d))
            .ok_or_else(|| fail(format!("shape {shape:?} overflows: more elements than memory can hold")))?;
        if data.len() != want {
            return Err(fail(format!(
                "shape {shape:?} needs {want} data bytes, file has {}",
                data.len()
            )));
        }
        Ok((dtype, shape, start + hlen))
    }

    /// Reads a `.npy` file.
    pub fn read(path: &Path) -> Result<Self, NpyError> {
        let bytes = std::fs::read(path).map_err(|error| NpyError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Self::from_vec(bytes, &path.display().to_string())
    }

    /// Writes a `.npy` file.
    pub fn write(&self, path: &Path) -> Result<(), NpyError> {
        std::fs::write(path, self.to_bytes()).map_err(|error| NpyError::Io {
            path: path.display().to_string(),
            error,
        })
    }
}

/// The header dict as numpy writes it, `{'descr': '<f4', 'fortran_order': False, 'shape':
/// (2, 3), }`: exactly these three keys, each once, and nothing else (numpy's own reader
/// refuses the same), so a damaged header is an error rather than a guess.
#[derive(Debug, PartialEq)]
struct Header {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// The `.npy` preamble and header for `shape`, with room reserved for `data_len` data bytes.
fn header_bytes(dtype: NpyDType, shape: &[usize], data_len: usize) -> Vec<u8> {
    let shape = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
        dtype.descr()
    );
    // The header (with the preamble and trailing newline) pads to a multiple of 64. Version
    // 1.0 has a 10-byte preamble with a u16 length; a longer header (thousands of
    // dimensions) needs version 2.0: 12 bytes with a u32 length.
    let v1 = 10 + header.len() + 1 <= usize::from(u16::MAX);
    let preamble = if v1 { 10 } else { 12 };
    let total = (preamble + header.len() + 1).div_ceil(64) * 64;
    header.push_str(&" ".repeat(total - preamble - header.len() - 1));
    header.push('\n');
    let mut out = Vec::with_capacity(total + data_len);
    out.extend_from_slice(b"\x93NUMPY");
    if v1 {
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&[2, 0]);
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    }
    out.extend_from_slice(header.as_bytes());
    out
}

/// A cursor over header text.
struct Cursor<'a> {
    rest: &'a str,
}

impl<'a> Cursor<'a> {
    fn skip_ws(&mut self) {
        self.rest = self.rest.trim_start_matches([' ', '\t', '\n', '\r']);
    }

    fn eat(&mut self, c: char) -> Result<(), String> {
        self.skip_ws();
        match self.rest.strip_prefix(c) {
            Some(r) => {
                self.rest = r;
                Ok(())
            }
            None => Err(format!("expected {c:?} at {:?}", self.snippet())),
        }
    }

    fn peek(&mut self) -> Option<char> {
        self.skip_ws();
        self.rest.chars().next()
    }

    fn snippet(&self) -> &'a str {
        let end = self.rest.char_indices().nth(12).map_or(self.rest.len(), |(i, _)| i);
        &self.rest[..end]
    }

    /// A Python string literal in single or double quotes (no escapes: numpy writes none).
    fn string(&mut self) -> Result<&'a str, String> {
        self.skip_ws();
        let q = self.rest.chars().next().filter(|&c| c == '\'' || c == '"').ok_or_else(|| format!("expected a string at {:?}", self.snippet()))?;
        let body = &self.rest[1..];
        let end = body.find(q).ok_or("unterminated string")?;
        self.rest = &body[end + 1..];
        Ok(&body[..end])
    }

    /// A run of identifier or digit characters.
    fn word(&mut self) -> &'a str {
        self.skip_ws();
        let end = self.rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(self.rest.len());
        let (w, r) = self.rest.split_at(end);
        self.rest = r;
        w
    }
}

impl Header {
    fn parse(text: &str) -> Result<Self, String> {
        let mut c = Cursor { rest: text };
        let (mut descr, mut fortran_order, mut shape) = (None, None, None);
        c.eat('{')?;
        while c.peek() != Some('}') {
            let key = c.string()?;
            c.eat(':')?;
            let seen = match key {
                "descr" => descr.replace(c.string()?.to_string()).is_some(),
                "fortran_order" => fortran_order
                    .replace(match c.word() {
                        "True" => true,
                        "False" => false,
                        other => return Err(format!("'fortran_order' is {other:?}, not True or False")),
                    })
                    .is_some(),
                "shape" => shape.replace(Self::shape(&mut c)?).is_some(),
                other => return Err(format!("unexpected key {other:?}")),
            };
            if seen {
                return Err(format!("key {key:?} appears twice"));
            }
            if c.peek() == Some(',') {
                c.eat(',')?;
            } else if c.peek() != Some('}') {
                return Err(format!("expected ',' or '}}' at {:?}", c.snippet()));
            }
        }
        c.eat('}')?;
        c.skip_ws();
        if !c.rest.is_empty() {
            return Err(format!("text after the dict: {:?}", c.snippet()));
        }
        Ok(Self {
            descr: descr.ok_or("no 'descr'")?,
            fortran_order: fortran_order.ok_or("no 'fortran_order'")?,
            shape: shape.ok_or("no 'shape'")?,
        })
    }

    /// A tuple of non-negative integers: `()`, `(3,)`, `(2, 3)`, `(2, 3,)`.
    fn shape(c: &mut Cursor<'_>) -> Result<Vec<usize>, String> {
        c.eat('(')?;
        let mut dims = Vec::new();
        while c.peek() != Some(')') {
            let w = c.word();
            if w.is_empty() || !w.bytes().all(|b| b.is_ascii_digit()) {
                let at = if w.is_empty() { c.snippet() } else { w };
                return Err(format!("bad shape entry {at:?}: entries are non-negative integers"));
            }
            dims.push(w.parse::<usize>().map_err(|_| format!("shape entry {w} is too large"))?);
            match c.peek() {
                Some(',') => c.eat(',')?,
                Some(')') if dims.len() > 1 => {}
                // `(3)` is an int in Python, not a tuple.
                _ => return Err(format!("expected ',' in the shape at {:?}", c.snippet())),
            }
        }
        c.eat(')')?;
        Ok(dims)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_dtype_shape_and_data() {
        let a = NpyArray::from_i8(vec![2, 3, 1], &[-128, -1, 0, 1, 2, 127]);
        let b = NpyArray::from_bytes(&a.to_bytes(), "mem").unwrap();
        assert_eq!(a, b);
        assert_eq!(a.to_bytes()[8..10], [118, 0]); // header padded so data starts at 128
    }

    #[test]
    fn the_copy_free_paths_equal_the_array_ones() {
        let values = [-128_i8, -1, 0, 1, 2, 127];
        let bytes = NpyArray::i8_file_bytes(&[2, 3, 1], &values);
        assert_eq!(bytes, NpyArray::from_i8(vec![2, 3, 1], &values).to_bytes());
        let a = NpyArray::from_vec(bytes.clone(), "mem").unwrap();
        assert_eq!(a, NpyArray::from_bytes(&bytes, "mem").unwrap());
        assert_eq!(a.into_i8().unwrap(), values);
        let u = NpyArray { dtype: NpyDType::UInt8, shape: vec![1], data: vec![200] };
        assert_eq!(u.clone().into_i8().unwrap_err(), u, "not int8: the array comes back");
        assert!(NpyArray::from_vec(b"\x93NUMPY".to_vec(), "short").is_err());
    }

    #[test]
    fn parses_numpy_written_header() {
        // What numpy 2 writes for np.zeros((2,), np.uint8).
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        let mut h = "{'descr': '|u1', 'fortran_order': False, 'shape': (2,), }".to_string();
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        bytes.extend_from_slice(&(h.len() as u16).to_le_bytes());
        bytes.extend_from_slice(h.as_bytes());
        bytes.extend_from_slice(&[7, 9]);
        let a = NpyArray::from_bytes(&bytes, "mem").unwrap();
        assert_eq!(
            (a.dtype, a.shape.clone(), a.data.clone()),
            (NpyDType::UInt8, vec![2], vec![7, 9])
        );
    }

    #[test]
    fn rejects_other_dtypes_with_a_clear_error() {
        let mut a = NpyArray::from_i8(vec![1], &[0]).to_bytes();
        let at = a.windows(3).position(|w| w == b"|i1").unwrap();
        a[at..at + 3].copy_from_slice(b"<i8");
        let e = NpyArray::from_bytes(&a, "x.npy").unwrap_err().to_string();
        assert!(e.contains("x.npy") && e.contains("<i8"), "{e}");
    }

    /// `.npy` bytes with `header` (padded as numpy pads it) and `data`.
    fn with_header(header: &str, data: &[u8]) -> Vec<u8> {
        let mut h = header.to_string();
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(h.len() as u16).to_le_bytes());
        bytes.extend_from_slice(h.as_bytes());
        bytes.extend_from_slice(data);
        bytes
    }

    /// 2^32 · 2^32 wraps to 0 in 64-bit arithmetic: unchecked, an empty data section would pass
    /// for this shape; (2^63 + 1) · 2 wraps to 2, and two bytes would pass for that one.
    #[test]
    fn shapes_whose_size_overflows_are_refused() {
        let big = "{'descr': '|i1', 'fortran_order': False, 'shape': (4294967296, 4294967296), }";
        let e = NpyArray::from_bytes(&with_header(big, &[]), "x.npy").unwrap_err().to_string();
        assert!(e.contains("x.npy") && e.contains("overflows"), "{e}");
        let wraps_to_one = "{'descr': '|i1', 'fortran_order': False, 'shape': (9223372036854775809, 2), }";
        let e = NpyArray::from_bytes(&with_header(wraps_to_one, &[7, 7]), "x.npy").unwrap_err().to_string();
        assert!(e.contains("overflows"), "{e}");
        let huge_entry = "{'descr': '|i1', 'fortran_order': False, 'shape': (99999999999999999999999,), }";
        assert!(NpyArray::from_bytes(&with_header(huge_entry, &[]), "x.npy").is_err());
    }

    /// Each header is one a numpy reader refuses too (`ast.literal_eval` plus the exact key
    /// set); the error names the file.
    #[test]
    fn malformed_headers_are_refused() {
        let data = [1u8, 2];
        let bad = [
            "{'descr': '|u1', 'fortran_order': Fals3, 'shape': (2,), }",
            "{'descr': '|u1', 'fortran_order': 0, 'shape': (2,), }",
            "{'descr': '|u1', 'shape': (2,), }",
            "{'descr': '|u1', 'fortran_order': False, }",
            "{'fortran_order': False, 'shape': (2,), }",
            "{'descr': '|u1', 'fortran_order': False, 'shape': (2,), 'shape': (2,), }",
            "{'descr': '|u1', 'fortran_order': False, 'shape': (2,), 'extra': 1, }",
            "{'descr': '|u1', 'fortran_order': False, 'shape': (2), }",
            "{'descr': '|u1', 'fortran_order': False, 'shape': (2,-1), }",
            "{'descr': '|u1', 'fortran_order': False, 'shape': 2, }",
            "{'descr': '|u1', 'fortran_order': False, 'shape': (2,) } trailing",
            "{'descr': '|u1' 'fortran_order': False, 'shape': (2,) }",
            "'descr': '|u1', 'fortran_order': False, 'shape': (2,)",
            "{'descr': '|u1, 'fortran_order': False, 'shape': (2,) }",
        ];
        for h in bad {
            let e = NpyArray::from_bytes(&with_header(h, &data), "bad.npy").err().unwrap_or_else(|| panic!("accepted {h}"));
            assert!(e.to_string().contains("bad.npy"), "{e}");
        }
        let e = NpyArray::from_bytes(&with_header(bad[0], &data), "bad.npy").unwrap_err().to_string();
        assert!(e.contains("Fals3"), "{e}");
    }

    /// Spellings numpy itself writes or accepts: no trailing comma, double quotes, key order,
    /// 0-d and multi-dimensional shapes, `True` (refused as Fortran order, by name).
    #[test]
    fn well_formed_headers_in_other_spellings_parse() {
        let ok = [
            ("{'descr': '|u1', 'fortran_order': False, 'shape': (2,)}", vec![2]),
            ("{\"descr\": \"|u1\", \"fortran_order\": False, \"shape\": (1, 2)}", vec![1, 2]),
            ("{'shape': (2, 1, ), 'fortran_order': False, 'descr': '|u1', }", vec![2, 1]),
        ];
        for (h, shape) in ok {
            let a = NpyArray::from_bytes(&with_header(h, &[1, 2]), "ok.npy").unwrap_or_else(|e| panic!("{h}: {e}"));
            assert_eq!((a.shape, a.data), (shape, vec![1, 2]));
        }
        let scalar = NpyArray::from_bytes(&with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (), }", &1.5f32.to_le_bytes()), "s.npy").unwrap();
        assert_eq!((scalar.shape.len(), scalar.as_f32()), (0, Some(vec![1.5])));
        let e = NpyArray::from_bytes(&with_header("{'descr': '|u1', 'fortran_order': True, 'shape': (2,), }", &[1, 2]), "f.npy").unwrap_err();
        assert!(e.to_string().contains("Fortran"), "{e}");
    }

    /// A header too long for version 1.0's u16 length (30,000 dimensions) is written as 2.0
    /// and reads back.
    #[test]
    fn long_headers_are_written_as_version_2() {
        let a = NpyArray { dtype: NpyDType::UInt8, shape: vec![1; 30_000], data: vec![5] };
        let bytes = a.to_bytes();
        assert_eq!(bytes[6], 2);
        assert_eq!(NpyArray::from_bytes(&bytes, "long.npy").unwrap(), a);
    }
}
