//! A small, strict reader and writer for NumPy `.npy` files holding little-endian `float64`
//! arrays in C order (format versions 1.0, 2.0 and 3.0).
//!
//! Only what the g-g-g-v tables need: `descr` must be `'<f8'`, `fortran_order` must be `False`
//! and the data must be exactly `prod(shape)·8` bytes. Every error names the file and what is
//! wrong.

use std::path::Path;

use crate::error::{Error, Result};

const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// A decoded array: its shape and its values in C order.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The shape (empty for a 0-d scalar).
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f64>,
}

/// Reads `path` (see the [module docs](self)).
pub fn read(path: &Path) -> Result<NpyArray> {
    let bytes = crate::error::read_bytes(path)?;
    parse(&bytes, &path.display().to_string())
}

/// Decodes the bytes of an `.npy` file; `name` is used in the error messages.
pub fn parse(bytes: &[u8], name: &str) -> Result<NpyArray> {
    let err = |msg: String| Error::parse(name, 0, msg);
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(err("not an .npy file (missing the \\x93NUMPY magic)".into()));
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (hlen, start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(err("truncated header length".into()));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        _ => {
            return Err(err(format!(
                "unsupported .npy format version {major}.{minor} (expected 1.0, 2.0 or 3.0)"
            )));
        }
    };
    let end = start
        .checked_add(hlen)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| err(format!("truncated header: {hlen} bytes announced")))?;
    let header = std::str::from_utf8(&bytes[start..end])
        .map_err(|_| err("header is not valid text".into()))?;
    let (descr, fortran, shape) = parse_header(header).map_err(|m| err(format!("header: {m}")))?;
    if descr != "<f8" {
        return Err(err(format!(
            "dtype {descr:?} is not supported; expected '<f8' (little-endian float64)"
        )));
    }
    if fortran {
        return Err(err(
            "fortran_order True is not supported; expected a C-order array".into(),
        ));
    }
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| err(format!("shape {shape:?} overflows")))?;
    let body = &bytes[end..];
    let need = count
        .checked_mul(8)
        .ok_or_else(|| err(format!("shape {shape:?} overflows")))?;
    if body.len() != need {
        return Err(err(format!(
            "{} data bytes for shape {shape:?}, expected {need} ({})",
            body.len(),
            if body.len() < need {
                "truncated"
            } else {
                "trailing bytes"
            }
        )));
    }
    let data = body
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunk of 8")))
        .collect();
    Ok(NpyArray { shape, data })
}

/// Parses the Python-literal header dict: `{'descr': '<f8', 'fortran_order': False, 'shape': (..), }`.
fn parse_header(h: &str) -> std::result::Result<(String, bool, Vec<usize>), String> {
    let h = h.trim_end_matches(['\n', ' ', '\0']).trim();
    let inner = h
        .strip_prefix('{')
        .and_then(|r| r.strip_suffix('}'))
        .ok_or_else(|| format!("not a dict: {h:?}"))?;
    let mut descr = None;
    let mut fortran = None;
    let mut shape = None;
    let mut rest = inner.trim();
    while !rest.is_empty() {
        let (key, r) = quoted(rest).ok_or_else(|| format!("expected a quoted key at {rest:?}"))?;
        let r = r
            .trim_start()
            .strip_prefix(':')
            .ok_or_else(|| format!("expected ':' after key {key:?}"))?
            .trim_start();
        let r = match key {
            "descr" => {
                let (v, r) =
                    quoted(r).ok_or_else(|| "descr: expected a quoted string".to_string())?;
                descr = Some(v.to_string());
                r
            }
            "fortran_order" => {
                if let Some(r) = r.strip_prefix("False") {
                    fortran = Some(false);
                    r
                } else if let Some(r) = r.strip_prefix("True") {
                    fortran = Some(true);
                    r
                } else {
                    return Err("fortran_order: expected True or False".into());
                }
            }
            "shape" => {
                let r = r
                    .strip_prefix('(')
                    .ok_or_else(|| "shape: expected a tuple".to_string())?;
                let close = r
                    .find(')')
                    .ok_or_else(|| "shape: unterminated tuple".to_string())?;
                let mut dims = Vec::new();
                for part in r[..close].split(',') {
                    let p = part.trim();
                    if p.is_empty() {
                        continue;
                    }
                    dims.push(
                        p.trim_end_matches('L')
                            .parse::<usize>()
                            .map_err(|_| format!("shape: bad dimension {p:?}"))?,
                    );
                }
                shape = Some(dims);
                &r[close + 1..]
            }
            other => return Err(format!("unexpected key {other:?}")),
        };
        let r = r.trim_start();
        rest = r.strip_prefix(',').unwrap_or(r).trim_start();
        if !r.starts_with(',') && !rest.is_empty() {
            return Err(format!("expected ',' at {rest:?}"));
        }
    }
    Ok((
        descr.ok_or("missing key 'descr'")?,
        fortran.ok_or("missing key 'fortran_order'")?,
        shape.ok_or("missing key 'shape'")?,
    ))
}

/// A `'…'` or `"…"` string at the start of `s`: (content, rest).
fn quoted(s: &str) -> Option<(&str, &str)> {
    let q = s.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let body = &s[1..];
    let end = body.find(q)?;
    Some((&body[..end], &body[end + 1..]))
}

/// Encodes `data` with `shape` as an NPY v1.0 file (header padded to a multiple of 64 bytes, as
/// numpy writes it). `data.len()` must equal the product of `shape`.
pub fn encode(shape: &[usize], data: &[f64]) -> Result<Vec<u8>> {
    let count: usize = shape.iter().product();
    if count != data.len() {
        return Err(Error::invalid(format!(
            "npy encode: {} values for shape {shape:?} (expected {count})",
            data.len()
        )));
    }
    let dims = match shape.len() {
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
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {dims}, }}");
    let total = 10 + header.len() + 1;
    let padded = total.div_ceil(64) * 64;
    header.extend(std::iter::repeat_n(' ', padded - total));
    header.push('\n');
    if header.len() > u16::MAX as usize {
        return Err(Error::invalid("npy encode: header too long for v1.0"));
    }
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    Ok(out)
}

/// Writes `data` with `shape` to `path` (see [`encode`]).
pub fn write(path: &Path, shape: &[usize], data: &[f64]) -> Result<()> {
    let bytes = encode(shape, data)?;
    crate::error::write_file(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_header_size() {
        let b = encode(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, f64::MIN_POSITIVE]).unwrap();
        assert_eq!((b.len() - 48) % 64, 0);
        let a = parse(&b, "x").unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data[5], f64::MIN_POSITIVE);
        let b1 = encode(&[250], &vec![0.5; 250]).unwrap();
        assert_eq!(parse(&b1, "y").unwrap().shape, vec![250]);
    }

    #[test]
    fn rejects_bad_files() {
        let b = encode(&[4], &[1.0; 4]).unwrap();
        let e = parse(&b[..b.len() - 3], "t.npy").unwrap_err().to_string();
        assert!(e.contains("t.npy") && e.contains("truncated"), "{e}");
        let mut d = b.clone();
        let pos = d.windows(3).position(|w| w == b"<f8").unwrap();
        d[pos + 1] = b'i';
        let e = parse(&d, "d.npy").unwrap_err().to_string();
        assert!(e.contains("d.npy") && e.contains("dtype"), "{e}");
        assert!(parse(b"hello world", "h.npy").is_err());
    }
}
