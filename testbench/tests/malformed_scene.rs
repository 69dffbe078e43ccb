//! Malformed scenes (PLY ascii and binary, `.tri`): every case's exact `file:line:col` or
//! byte-offset message and exit status 1 through `morpho info`; NaN/∞ are rejected at load.

mod cli_common;
use cli_common::*;

const PLY: &[Case] = &[
    ("bad_element_count.ply", &[":3:16: bad header: element count `-3` is not a non-negative integer"]),
    ("bad_number.ply", &[":11:1: element `vertex` row 1 property `x`: bad number `1.0.0`: not a number"]),
    ("bad_type.ply", &[":4:10: bad header: unknown property type `flaot`"]),
    ("empty_element_forged_count.ply", &[":7:1: bad header: element `pad` declares 4000000000 rows but no properties"]),
    ("bad_version.ply", &[":2:14: unsupported PLY version `2.0` (only 1.0 is defined)"]),
    ("binary_big_endian_inf.ply", &[": byte 198: element `vertex` row 2 property `z`: non-finite value inf for `z`"]),
    ("binary_index_out_of_range.ply", &[": byte 214: element `face` row 0 property `vertex_indices`: vertex index -1 out of range (the file has 3 vertices)"]),
    ("binary_nan.ply", &[": byte 185: element `vertex` row 1 property `y`: non-finite value NaN for `y`"]),
    ("binary_trailing.ply", &[": byte 218: count mismatch: data after the last element (the header declares 3 vertex, 1 face)"]),
    ("binary_truncated_face.ply", &[": byte 214: element `face` row 0 property `vertex_indices`: truncated data: the file ends inside a 4-byte int value"]),
    ("binary_truncated_vertex.ply", &[": byte 189: element `vertex` row 1 property `z`: truncated data: the file ends inside a 4-byte float value"]),
    ("data_after_last.ply", &[":14:1: count mismatch: data after the last element (the header declares 3 vertex, 1 face)"]),
    ("duplicate_property.ply", &[":5:16: bad header: duplicate property `x` in element `vertex`"]),
    ("float_list_count.ply", &[":8:15: bad header: list count type must be an integer type, not `float`"]),
    ("forged_count.ply", &[":11:1: element `vertex` row 3: truncated data: the file ends after 3 of 4000000000 `vertex` rows"]),
    ("huge_polygon.ply", &[":13:1: element `face` row 0 property `vertex_indices`: unsupported: a face with 4294967295 vertices (limit 65536)"]),
    ("index_out_of_range.ply", &[":13:7: element `face` row 0 property `vertex_indices`: vertex index 7 out of range (the file has 3 vertices)"]),
    ("inf_coordinate.ply", &[":12:5: element `vertex` row 2 property `z`: non-finite value -inf for `z`"]),
    ("missing_z.ply", &[":6:1: missing vertex property `z`"]),
    ("nan_coordinate.ply", &[":11:3: element `vertex` row 1 property `y`: non-finite value NaN for `y`"]),
    ("negative_list_count.ply", &[":13:1: element `face` row 0 property `vertex_indices`: bad number `-3`: a list count must be a non-negative integer"]),
    ("no_end_header.ply", &[":9:1: truncated data: the header has no `end_header` line"]),
    ("no_vertex.ply", &[":5:1: missing `vertex` element"]),
    ("not_ply.ply", &[":1:1: not a PLY file: the first line must be `ply`"]),
    ("property_before_element.ply", &[":3:1: bad header: `property` before any `element`"]),
    ("short_list.ply", &[":13:6: element `face` row 0 property `vertex_indices`: count mismatch: the row ends after 3 values; the header declares more"]),
    ("too_few_values.ply", &[":11:4: element `vertex` row 1 property `z`: count mismatch: the row ends after 2 values; the header declares more"]),
    ("too_many_values.ply", &[":11:7: element `vertex` row 1: count mismatch: the row has more values than the header declares (3 expected)"]),
    ("truncated_body.ply", &[":12:1: element `vertex` row 2: truncated data: the file ends after 2 of 3 `vertex` rows"]),
    ("uchar_out_of_range.ply", &[":12:7: element `vertex` row 1 property `red`: bad number `300`: out of range for uchar"]),
    ("unknown_format.ply", &[":2:8: unknown PLY format `binary_middle_endian` (expected ascii, binary_little_endian or binary_big_endian)"]),
    ("unknown_keyword.ply", &[":3:1: bad header: unknown header keyword `elemnt`"]),
];

const TRI: &[Case] = &[
    ("bad_count.tri", &[":2:15: bad number `-1`: `numTriangulos` must be a non-negative integer"]),
    ("bad_keyword.tri", &[":3:1: element `Triangulo` row 0: syntax error: expected `Triangulo`, found `Triangle`"]),
    ("bad_number.tri", &[":3:63: element `Triangulo` row 0 property `Rg2`: bad number `x1`: `Rg2` must be a number"]),
    ("binary_garbage.tri", &[":1:1: syntax error: expected `Coordenadas` or `numTriangulos`, found `\\u{0}��Coordenadas��`"]),
    ("coordenadas_short.tri", &[":1:25: count mismatch: the line ends before `height`"]),
    ("count_not_integer.tri", &[":2:15: bad number `1.5`: `numTriangulos` must be a non-negative integer"]),
    ("empty.tri", &[":1:1: syntax error: expected `Coordenadas` or `numTriangulos`, found end of file"]),
    ("extra_triangle.tri", &[":4:1: count mismatch: more data after the 1 triangles declared by numTriangulos"]),
    ("forged_count.tri", &[":4:1: truncated data: the file ends after 1 of 99999999999999 triangles"]),
    ("inf.tri", &[":3:59: element `Triangulo` row 0 property `nz2`: non-finite value inf for `nz2`"]),
    ("long_record.tri", &[":3:67: element `Triangulo` row 0: count mismatch: unexpected extra values at the end of the line"]),
    ("nan.tri", &[":3:32: element `Triangulo` row 0 property `y1`: non-finite value NaN for `y1`"]),
    ("no_count.tri", &[":2:1: syntax error: expected `numTriangulos`, found `Triangulo`"]),
    ("record_spans_lines.tri", &[":3:47: element `Triangulo` row 0 property `x2`: count mismatch: the line ends before `x2`"]),
    ("short_record.tri", &[":3:64: element `Triangulo` row 0 property `Rb2`: count mismatch: the line ends before `Rb2`"]),
    ("truncated.tri", &[":4:1: truncated data: the file ends after 1 of 3 triangles"]),
    ("viewport_inverted.tri", &[":1:1: invalid parameter: Coordenadas: viewport must have xmin < xmax and ymin < ymax (got x 1..-1, y -1..1)"]),
    ("viewport_too_large.tri", &[":1:1: invalid parameter: Coordenadas: image size 40000x64 out of range (each side 1..=32768)"]),
    ("viewport_zero.tri", &[":1:1: invalid parameter: Coordenadas: image size 0x64 out of range (each side 1..=32768)"]),
];

#[test]
fn ply_corpus() {
    check("ply", &["info"], PLY);
}

#[test]
fn tri_corpus() {
    check("tri", &["info"], TRI);
}
