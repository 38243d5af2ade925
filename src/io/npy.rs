//! Minimal `.npy` (NumPy format 1.0–3.0) reader and writer for 2-D arrays: reads `f8`, `f4`,
//! `i8`, `i4`, `u1` and `b1` (little-endian or byte-sized, C order) and writes `<f8`.

use ndarray::Array2;

/// Why a `.npy` file could not be used; the CLI adds the file name.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum NpyError {
    #[error("not a .npy file (bad magic string)")]
    BadMagic,
    #[error("malformed .npy header: {0}")]
    BadHeader(String),
    #[error("unsupported dtype '{0}' (expected float64, float32, int64, int32, uint8 or bool)")]
    UnsupportedDtype(String),
    #[error("Fortran-ordered arrays are not supported; save with C order (np.ascontiguousarray)")]
    FortranOrder,
    #[error("expected a 2-D array, got shape {0:?}")]
    NotTwoD(Vec<usize>),
    #[error("file is truncated: header promises {expected} bytes of data, found {found}")]
    Truncated { expected: usize, found: usize },
}

/// A parsed 2-D array with its original dtype.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    pub dtype: String,
    pub data: Array2<f64>,
}

fn header_value<'a>(header: &'a str, key: &str) -> Result<&'a str, NpyError> {
    let pat = format!("'{key}':");
    let start = header
        .find(&pat)
        .ok_or_else(|| NpyError::BadHeader(format!("no '{key}' key")))?
        + pat.len();
    Ok(header[start..].trim_start())
}

/// Parses `.npy` bytes into an `f64` array (any supported dtype is converted).
pub fn parse(bytes: &[u8]) -> Result<NpyArray, NpyError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(NpyError::BadMagic);
    }
    let major = bytes[6];
    let (hlen, hstart) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        _ => {
            return Err(NpyError::BadHeader(format!(
                "unknown format version {major}"
            )));
        }
    };
    let header = bytes
        .get(hstart..hstart + hlen)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| NpyError::BadHeader("header is cut short or not text".into()))?;
    let descr = header_value(header, "descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.split('\'').next())
        .ok_or_else(|| NpyError::BadHeader("descr is not a string".into()))?
        .to_string();
    if header_value(header, "fortran_order")?.starts_with("True") {
        return Err(NpyError::FortranOrder);
    }
    let shape_text = header_value(header, "shape")?;
    let inner = shape_text
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| NpyError::BadHeader("shape is not a tuple".into()))?;
    let shape: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| NpyError::BadHeader(format!("bad shape entry '{s}'")))
        })
        .collect::<Result<_, _>>()?;
    if shape.len() != 2 {
        return Err(NpyError::NotTwoD(shape));
    }
    let (rows, cols) = (shape[0], shape[1]);
    let count = rows * cols;
    let (size, conv): (usize, fn(&[u8]) -> f64) = match descr.as_str() {
        "<f8" => (8, |b| f64::from_le_bytes(b.try_into().unwrap())),
        "<f4" => (4, |b| f32::from_le_bytes(b.try_into().unwrap()) as f64),
        "<i8" => (8, |b| i64::from_le_bytes(b.try_into().unwrap()) as f64),
        "<i4" => (4, |b| i32::from_le_bytes(b.try_into().unwrap()) as f64),
        "|u1" | "<u1" => (1, |b| b[0] as f64),
        "|b1" | "<b1" => (1, |b| if b[0] != 0 { 1.0 } else { 0.0 }),
        other => return Err(NpyError::UnsupportedDtype(other.to_string())),
    };
    let data = &bytes[hstart + hlen..];
    if data.len() < count * size {
        return Err(NpyError::Truncated {
            expected: count * size,
            found: data.len(),
        });
    }
    let values: Vec<f64> = data[..count * size].chunks_exact(size).map(conv).collect();
    Ok(NpyArray {
        dtype: descr,
        data: Array2::from_shape_vec((rows, cols), values).expect("shape checked"),
    })
}

/// Serialises a 2-D `f64` array as `.npy` (version 1.0, `<f8`, C order).
pub fn to_bytes(a: &Array2<f64>) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        a.nrows(),
        a.ncols()
    );
    // Pad so that magic + 2 + 2 + header (with its newline) is a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * a.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in a.iter() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}
