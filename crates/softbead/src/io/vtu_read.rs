//! Reads back VTU files of the kind [`super::vtu`] writes: one piece, arrays inline
//! as `binary` (base64, UInt32 or UInt64 header, uncompressed) or `ascii`, little
//! endian. For tests and tools that check written output; not a general VTK reader
//! (no appended data, no compression) and not a restart format — restarts read
//! checkpoints.

use super::base64::{self, Base64Error};
use crate::mesh::Point;

/// A named data array, converted to `f64`.
#[derive(Clone, Debug, PartialEq)]
pub struct DataArray {
    /// The `Name` attribute.
    pub name: String,
    /// Values per tuple (`NumberOfComponents`, default 1).
    pub num_components: usize,
    /// All values, tuples interleaved.
    pub values: Vec<f64>,
}

impl DataArray {
    /// Tuple `i`.
    pub fn tuple(&self, i: usize) -> &[f64] {
        &self.values[i * self.num_components..(i + 1) * self.num_components]
    }

    /// Number of tuples.
    pub fn num_tuples(&self) -> usize {
        self.values.len() / self.num_components
    }
}

/// The content of one VTU file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VtuFile {
    /// Point coordinates.
    pub points: Vec<Point>,
    /// All cells' point ids, concatenated.
    pub connectivity: Vec<i64>,
    /// End of each cell in `connectivity`.
    pub offsets: Vec<i64>,
    /// VTK cell type of each cell.
    pub types: Vec<u8>,
    /// Arrays in `PointData`.
    pub point_data: Vec<DataArray>,
    /// Arrays in `CellData`.
    pub cell_data: Vec<DataArray>,
    /// Arrays in `FieldData`.
    pub field_data: Vec<DataArray>,
}

/// Why a text could not be read as a VTU file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VtuReadError {
    /// The structure is not what a VTU file has.
    #[error("malformed VTU: {0}")]
    Malformed(String),
    /// A feature this reader does not implement.
    #[error("unsupported VTU feature: {0}")]
    Unsupported(String),
    /// An array's base64 text is invalid.
    #[error("array {array:?}: {source}")]
    Base64 {
        /// The array's name (or its role, e.g. `connectivity`).
        array: String,
        /// What is wrong.
        source: Base64Error,
    },
}

fn malformed(msg: impl Into<String>) -> VtuReadError {
    VtuReadError::Malformed(msg.into())
}

#[derive(Clone, Copy, PartialEq)]
enum Section {
    None,
    PointData,
    CellData,
    FieldData,
    Points,
    Cells,
}

impl VtuFile {
    /// Parses a VTU text.
    pub fn parse(text: &str) -> Result<Self, VtuReadError> {
        let mut file = VtuFile::default();
        let mut header_bytes = 4;
        let mut section = Section::None;
        let mut counts: Option<(usize, usize)> = None;
        let mut rest = text;
        while let Some(start) = rest.find('<') {
            let end = rest[start..]
                .find('>')
                .ok_or_else(|| malformed("unterminated tag"))?
                + start;
            let tag = &rest[start + 1..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                if matches!(
                    name.trim(),
                    "PointData" | "CellData" | "FieldData" | "Points" | "Cells"
                ) {
                    section = Section::None;
                }
                continue;
            }
            let name = tag.split_whitespace().next().unwrap_or("");
            let self_closing = tag.ends_with('/');
            match name {
                "VTKFile" => {
                    if attribute(tag, "type") != Some("UnstructuredGrid") {
                        return Err(malformed("not an UnstructuredGrid file"));
                    }
                    if attribute(tag, "byte_order").is_some_and(|b| b != "LittleEndian") {
                        return Err(VtuReadError::Unsupported("big-endian data".into()));
                    }
                    if attribute(tag, "compressor").is_some() {
                        return Err(VtuReadError::Unsupported("compressed data".into()));
                    }
                    header_bytes = match attribute(tag, "header_type") {
                        None | Some("UInt32") => 4,
                        Some("UInt64") => 8,
                        Some(other) => return Err(malformed(format!("header_type {other:?}"))),
                    };
                }
                "Piece" => {
                    if counts.is_some() {
                        return Err(VtuReadError::Unsupported("more than one Piece".into()));
                    }
                    let count = |key| {
                        attribute(tag, key)
                            .and_then(|v| v.parse::<usize>().ok())
                            .ok_or_else(|| malformed(format!("Piece without a valid {key}")))
                    };
                    counts = Some((count("NumberOfPoints")?, count("NumberOfCells")?));
                }
                "PointData" | "CellData" | "FieldData" | "Points" | "Cells" if !self_closing => {
                    section = match name {
                        "PointData" => Section::PointData,
                        "CellData" => Section::CellData,
                        "FieldData" => Section::FieldData,
                        "Points" => Section::Points,
                        _ => Section::Cells,
                    };
                }
                "DataArray" => {
                    let close = rest
                        .find("</DataArray>")
                        .ok_or_else(|| malformed("DataArray without an end tag"))?;
                    let content = if self_closing { "" } else { &rest[..close] };
                    if !self_closing {
                        rest = &rest[close + "</DataArray>".len()..];
                    }
                    let array = read_array(tag, content, header_bytes)?;
                    match section {
                        Section::PointData => file.point_data.push(array),
                        Section::CellData => file.cell_data.push(array),
                        Section::FieldData => file.field_data.push(array),
                        Section::Points => {
                            if array.num_components != 3 {
                                return Err(malformed("Points need 3 components"));
                            }
                            file.points = array
                                .values
                                .chunks_exact(3)
                                .map(|p| [p[0], p[1], p[2]])
                                .collect();
                        }
                        Section::Cells => {
                            let ints = || array.values.iter().map(|&v| v as i64).collect();
                            match array.name.as_str() {
                                "connectivity" => file.connectivity = ints(),
                                "offsets" => file.offsets = ints(),
                                "types" => {
                                    file.types = array.values.iter().map(|&v| v as u8).collect()
                                }
                                other => return Err(malformed(format!("Cells array {other:?}"))),
                            }
                        }
                        Section::None => return Err(malformed("DataArray outside a section")),
                    }
                }
                _ => {}
            }
        }
        let (num_points, num_cells) = counts.ok_or_else(|| malformed("no Piece"))?;
        file.check(num_points, num_cells)?;
        Ok(file)
    }

    fn check(&self, num_points: usize, num_cells: usize) -> Result<(), VtuReadError> {
        if self.points.len() != num_points {
            return Err(malformed(format!(
                "{} points, Piece says {num_points}",
                self.points.len()
            )));
        }
        if self.offsets.len() != num_cells || self.types.len() != num_cells {
            return Err(malformed(format!(
                "cell arrays do not have {num_cells} entries"
            )));
        }
        let mut previous = 0;
        for &o in &self.offsets {
            if o < previous || o as usize > self.connectivity.len() {
                return Err(malformed("offsets not increasing within the connectivity"));
            }
            previous = o;
        }
        if previous as usize != self.connectivity.len() {
            return Err(malformed(
                "offsets do not end at the end of the connectivity",
            ));
        }
        if self
            .connectivity
            .iter()
            .any(|&p| p < 0 || p as usize >= num_points)
        {
            return Err(malformed("connectivity names a point that does not exist"));
        }
        for (a, n) in self
            .point_data
            .iter()
            .map(|a| (a, num_points))
            .chain(self.cell_data.iter().map(|a| (a, num_cells)))
        {
            if a.values.len() != n * a.num_components {
                return Err(malformed(format!(
                    "array {:?} has {} values",
                    a.name,
                    a.values.len()
                )));
            }
        }
        Ok(())
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.offsets.len()
    }

    /// The point ids of cell `c`.
    pub fn cell(&self, c: usize) -> &[i64] {
        let start = if c == 0 {
            0
        } else {
            self.offsets[c - 1] as usize
        };
        &self.connectivity[start..self.offsets[c] as usize]
    }

    /// The point array called `name`.
    pub fn point_array(&self, name: &str) -> Option<&DataArray> {
        self.point_data.iter().find(|a| a.name == name)
    }

    /// The cell array called `name`.
    pub fn cell_array(&self, name: &str) -> Option<&DataArray> {
        self.cell_data.iter().find(|a| a.name == name)
    }

    /// The `TimeValue` field data, if present.
    pub fn time(&self) -> Option<f64> {
        self.field_data
            .iter()
            .find(|a| a.name == "TimeValue")
            .and_then(|a| a.values.first().copied())
    }
}

fn read_array(tag: &str, content: &str, header_bytes: usize) -> Result<DataArray, VtuReadError> {
    let name = attribute(tag, "Name").map(xml_unescape).unwrap_or_default();
    let num_components = match attribute(tag, "NumberOfComponents") {
        None => 1,
        Some(v) => v
            .parse::<usize>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| malformed(format!("array {name:?}: NumberOfComponents {v:?}")))?,
    };
    let ty =
        attribute(tag, "type").ok_or_else(|| malformed(format!("array {name:?} without type")))?;
    let size = match ty {
        "Int8" | "UInt8" => 1,
        "Int16" | "UInt16" => 2,
        "Int32" | "UInt32" | "Float32" => 4,
        "Int64" | "UInt64" | "Float64" => 8,
        other => return Err(VtuReadError::Unsupported(format!("array type {other:?}"))),
    };
    let values = match attribute(tag, "format") {
        Some("ascii") => content
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| malformed(format!("array {name:?}: bad ascii value")))?,
        Some("binary") => {
            let bytes = base64::decode(content).map_err(|source| VtuReadError::Base64 {
                array: name.clone(),
                source,
            })?;
            if bytes.len() < header_bytes {
                return Err(malformed(format!("array {name:?}: no byte-count header")));
            }
            let (header, data) = bytes.split_at(header_bytes);
            let mut count = [0u8; 8];
            count[..header_bytes].copy_from_slice(header);
            let count = u64::from_le_bytes(count) as usize;
            if count != data.len() || count % size != 0 {
                return Err(malformed(format!(
                    "array {name:?}: header says {count} bytes, found {}",
                    data.len()
                )));
            }
            data.chunks_exact(size).map(|b| convert(ty, b)).collect()
        }
        other => return Err(VtuReadError::Unsupported(format!("array format {other:?}"))),
    };
    Ok(DataArray {
        name,
        num_components,
        values,
    })
}

fn convert(ty: &str, b: &[u8]) -> f64 {
    let a = |n: usize| -> [u8; 8] {
        let mut x = [0u8; 8];
        x[..n].copy_from_slice(&b[..n]);
        x
    };
    match ty {
        "Int8" => b[0] as i8 as f64,
        "UInt8" => b[0] as f64,
        "Int16" => i16::from_le_bytes([b[0], b[1]]) as f64,
        "UInt16" => u16::from_le_bytes([b[0], b[1]]) as f64,
        "Int32" => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        "UInt32" => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        "Float32" => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        "Int64" => i64::from_le_bytes(a(8)) as f64,
        "UInt64" => u64::from_le_bytes(a(8)) as f64,
        _ => f64::from_le_bytes(a(8)),
    }
}

/// The value of attribute `key` in a tag's text (`key="value"`), not unescaped.
pub(crate) fn attribute<'t>(tag: &'t str, key: &str) -> Option<&'t str> {
    let mut rest = tag;
    while let Some(eq) = rest.find('=') {
        let before = rest[..eq].trim_end();
        let name_start = before
            .rfind(|c: char| c.is_whitespace() || c == '<')
            .map_or(0, |i| i + 1);
        let name = &before[name_start..];
        let after = rest[eq + 1..].trim_start();
        let quote = after.chars().next()?;
        if quote != '"' && quote != '\'' {
            return None;
        }
        let len = after[1..].find(quote)?;
        if name == key {
            return Some(&after[1..1 + len]);
        }
        rest = &after[len + 2..];
    }
    None
}

/// Undoes the escapes of the five XML special characters.
pub(crate) fn xml_unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_are_matched_by_whole_name() {
        let tag = r#"DataArray type="Float64" Name="u" NumberOfComponents='3' format="binary""#;
        assert_eq!(attribute(tag, "Name"), Some("u"));
        assert_eq!(attribute(tag, "NumberOfComponents"), Some("3"));
        assert_eq!(attribute(tag, "type"), Some("Float64"));
        assert_eq!(attribute(tag, "ame"), None);
        assert_eq!(xml_unescape("a&lt;b&amp;amp;"), "a<b&amp;");
    }

    #[test]
    fn reads_an_ascii_file_with_a_uint32_header_binary_array() {
        // Byte count 8 (UInt32) then 1.0f64, encoded as one stream.
        let mut bytes = 8u32.to_le_bytes().to_vec();
        bytes.extend_from_slice(&1.0f64.to_le_bytes());
        let mut text = Vec::new();
        let mut b = super::base64::Base64Writer::new(&mut text);
        b.write_bytes(&bytes).unwrap();
        b.finish().unwrap();
        let coded = String::from_utf8(text).unwrap();
        let vtu = format!(
            r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="1">
<PointData><DataArray type="Float32" Name="p" format="ascii">1 2 3 4</DataArray></PointData>
<CellData><DataArray type="Float64" Name="c" format="binary">{coded}</DataArray></CellData>
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">
0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>
<Cells><DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">10</DataArray></Cells>
</Piece></UnstructuredGrid></VTKFile>"#
        );
        let f = VtuFile::parse(&vtu).unwrap();
        assert_eq!(f.points[3], [0.0, 0.0, 1.0]);
        assert_eq!(f.cell(0), &[0, 1, 2, 3]);
        assert_eq!(f.types, vec![10]);
        assert_eq!(f.point_array("p").unwrap().values, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(f.cell_array("c").unwrap().values, vec![1.0]);
        assert!(VtuFile::parse(&vtu.replace(">4</DataArray>", ">5</DataArray>")).is_err());
    }
}
