//! OctoMap's files: `.bt` (binary, maximum likelihood), `.ot` (full log-odds) and `.graph`
//! (scans with poses, the input of OctoMap's `graph2tree`).
//!
//! Formats as OctoMap 1.9 writes them (`AbstractOccupancyOcTree::writeBinaryConst`,
//! `OccupancyOcTreeBase::writeBinaryNode`, `OcTreeBaseImpl::writeNodesRecurs`, `ScanGraph`):
//!
//! - `.bt`: the text header `# Octomap OcTree binary file`, `id OcTree`, `size N` (number of
//!   nodes), `res R`, `data`, then the tree depth-first from the root, two bytes per inner node:
//!   child `i` owns bits `2(i % 4)` and `2(i % 4) + 1` of byte `i / 4`: neither set is unknown,
//!   the lower alone a free leaf, the upper alone an occupied leaf, both an inner node whose
//!   bytes follow later, in child order.
//!   Reading sets leaves to the clamping bounds.
//! - `.ot`: header `# Octomap OcTree file`, same fields, then per node its `f32` log-odds and a
//!   byte with bit `i` set when child `i` exists, children following depth-first.
//! - `.graph`: `u32` node count; per node a point cloud (`u32` count, each point `i32 3` then
//!   three `f64`), the pose (translation as `i32 3` + three `f64`, quaternion as `i32 4` + `u, x,
//!   y, z` in `f64`) and a `u32` id; then a `u32` edge count. All little-endian.

use crate::key::TREE_DEPTH;
use crate::tree::{Block, OccupancyOcTree, EMPTY_BLOCK, LEAF, UNKNOWN};
use crate::{MapError, OccupancyParams};
use std::io::Write;
use std::path::Path;

const BT_HEADER: &str = "# Octomap OcTree binary file";
const OT_HEADER: &str = "# Octomap OcTree file";

fn fmt_err(name: &str, field: &'static str, detail: impl Into<String>) -> MapError {
    MapError::Format {
        source_name: name.to_string(),
        field,
        detail: detail.into(),
    }
}

fn header_text(first_line: &str, size: usize, res: f64) -> String {
    format!(
        "{first_line}\n# (feel free to add / change comments, but leave the first line as it is!)\n#\nid OcTree\nsize {size}\nres {res}\ndata\n"
    )
}

/// Parsed header: node count, resolution, offset of the binary data.
struct Header {
    size: u64,
    res: f64,
    data_at: usize,
}

/// OctoMap's `AbstractOcTree::readHeader`: tokens `id`, `size`, `res`, `#` comments, up to `data`.
fn parse_header(bytes: &[u8], first: &str, name: &str) -> Result<Header, MapError> {
    let nl = bytes
        .iter()
        .position(|&b| b == b'\n')
        .unwrap_or(bytes.len());
    let line = String::from_utf8_lossy(&bytes[..nl]);
    if !line.starts_with(first) {
        return Err(fmt_err(
            name,
            "first line",
            format!(
                "expected it to start with {first:?}, found {:?}",
                line.chars().take(60).collect::<String>()
            ),
        ));
    }
    let mut pos = (nl + 1).min(bytes.len());
    let mut id: Option<String> = None;
    let mut size: Option<u64> = None;
    let mut res: Option<f64> = None;
    let skip_line = |p: &mut usize| {
        while *p < bytes.len() && bytes[*p] != b'\n' {
            *p += 1;
        }
        *p = (*p + 1).min(bytes.len());
    };
    let token = |p: &mut usize| -> Option<String> {
        while *p < bytes.len() && bytes[*p].is_ascii_whitespace() {
            *p += 1;
        }
        let start = *p;
        while *p < bytes.len() && !bytes[*p].is_ascii_whitespace() {
            *p += 1;
        }
        (start < *p).then(|| String::from_utf8_lossy(&bytes[start..*p]).into_owned())
    };
    loop {
        let Some(t) = token(&mut pos) else {
            return Err(fmt_err(name, "header", "ended before the `data` line"));
        };
        match t.as_str() {
            "data" => {
                skip_line(&mut pos);
                break;
            }
            "id" => id = token(&mut pos),
            "size" => {
                let v = token(&mut pos).unwrap_or_default();
                size = Some(
                    v.parse()
                        .map_err(|_| fmt_err(name, "size", format!("not a node count: {v:?}")))?,
                );
            }
            "res" => {
                let v = token(&mut pos).unwrap_or_default();
                res = Some(
                    v.parse()
                        .map_err(|_| fmt_err(name, "res", format!("not a number: {v:?}")))?,
                );
            }
            t if t.starts_with('#') => skip_line(&mut pos),
            _ => skip_line(&mut pos),
        }
    }
    match id.as_deref() {
        Some("OcTree") | Some("1") => {}
        Some(other) => {
            return Err(fmt_err(
                name,
                "id",
                format!("{other:?} is not an occupancy OcTree (only `OcTree` is supported)"),
            ))
        }
        None => return Err(fmt_err(name, "id", "missing")),
    }
    let res = res.ok_or_else(|| fmt_err(name, "res", "missing"))?;
    if !(res.is_finite() && res > 0.0) {
        return Err(fmt_err(
            name,
            "res",
            format!("must be a positive resolution in metres, found {res}"),
        ));
    }
    let size = size.ok_or_else(|| fmt_err(name, "size", "missing"))?;
    Ok(Header {
        size,
        res,
        data_at: pos,
    })
}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    name: &'a str,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], MapError> {
        if self.pos + n > self.bytes.len() {
            return Err(fmt_err(
                self.name,
                "data",
                format!("truncated at byte {} (needed {n} more)", self.pos),
            ));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
}

impl OccupancyOcTree {
    // ------------------------------------------------------------------------ .bt

    /// The tree as `.bt` bytes: the maximum-likelihood tree (every node free or occupied by the
    /// threshold, eight equal leaf siblings collapsed), as OctoMap's `writeBinary` writes it.
    /// The tree itself is left unchanged. The root is always written as an inner node.
    pub fn to_bt_bytes(&self) -> Vec<u8> {
        let mut data = Vec::new();
        let mut count = 0usize;
        let (root, root_value) = self.root();
        if root != UNKNOWN {
            count = 1;
            let root_block = if root == LEAF {
                // a leaf root: write eight equal children so that the meaning survives
                Block {
                    value: [root_value; 8],
                    child: [LEAF; 8],
                }
            } else {
                self.blocks[root as usize]
            };
            self.write_bt_block(&root_block, &mut data, &mut count, false);
        }
        let mut out = header_text(BT_HEADER, count, self.resolution()).into_bytes();
        out.extend_from_slice(&data);
        out
    }

    /// Writes the two bytes of an inner node and its subtrees. Returns `Some(occupied)` when the
    /// node collapsed to a maximum-likelihood leaf (then nothing is left in `out`).
    fn write_bt_block(
        &self,
        blk: &Block,
        out: &mut Vec<u8>,
        count: &mut usize,
        may_collapse: bool,
    ) -> Option<bool> {
        let at = out.len();
        out.extend_from_slice(&[0, 0]);
        let mut codes = [0u8; 8];
        for (c, code) in codes.iter_mut().enumerate() {
            *code = match blk.child[c] {
                UNKNOWN => 0b00,
                LEAF => {
                    if self.is_occupied_log_odds(blk.value[c]) {
                        0b10 // bit 2i+1: occupied
                    } else {
                        0b01 // bit 2i: free
                    }
                }
                cb => match self.write_bt_block(&self.blocks[cb as usize], out, count, true) {
                    Some(true) => 0b10,
                    Some(false) => 0b01,
                    None => 0b11,
                },
            };
        }
        if may_collapse && (codes.iter().all(|&c| c == 0b10) || codes.iter().all(|&c| c == 0b01)) {
            // all children are leaves of one state: only our two placeholder bytes were written
            out.truncate(at);
            return Some(codes[0] == 0b10);
        }
        let mut b = [0u8; 2];
        for (c, &code) in codes.iter().enumerate() {
            b[c / 4] |= code << (2 * (c % 4));
            if code != 0 {
                *count += 1;
            }
        }
        out[at] = b[0];
        out[at + 1] = b[1];
        None
    }

    /// Reads a `.bt` file's bytes (`name` is used in error messages). Leaves get the clamping
    /// bounds of `params` as log-odds, inner nodes the maximum of their children (as OctoMap).
    pub fn from_bt_bytes(
        bytes: &[u8],
        params: OccupancyParams,
        name: &str,
    ) -> Result<Self, MapError> {
        let h = parse_header(bytes, BT_HEADER, name)?;
        let mut tree = OccupancyOcTree::new(h.res, params)?;
        if h.size > 0 {
            let mut cur = Cursor {
                bytes,
                pos: h.data_at,
                name,
            };
            let root = tree.push_block(EMPTY_BLOCK);
            tree.set_root(root, 0.0);
            tree.num_nodes = 1;
            tree.read_bt_node(&mut cur, root, 0)?;
            tree.set_inner_value(0, 0);
        }
        if tree.num_nodes as u64 != h.size {
            return Err(fmt_err(
                name,
                "size",
                format!(
                    "header says {} nodes, the data holds {}",
                    h.size, tree.num_nodes
                ),
            ));
        }
        Ok(tree)
    }

    fn read_bt_node(&mut self, cur: &mut Cursor, block: u32, depth: u32) -> Result<(), MapError> {
        let b = cur.take(2)?;
        let (b0, b1) = (b[0], b[1]);
        let (lo, hi) = (self.lo.clamp_min, self.lo.clamp_max);
        let mut inner = [false; 8];
        for (c, is_inner) in inner.iter_mut().enumerate() {
            let byte = if c < 4 { b0 } else { b1 };
            let code = (byte >> (2 * (c % 4))) & 0b11;
            let blk = &mut self.blocks[block as usize];
            match code {
                0b01 => {
                    blk.child[c] = LEAF;
                    blk.value[c] = lo;
                }
                0b10 => {
                    blk.child[c] = LEAF;
                    blk.value[c] = hi;
                }
                0b11 => *is_inner = true,
                _ => continue,
            }
            self.num_nodes += 1;
        }
        for (c, &is_inner) in inner.iter().enumerate() {
            if is_inner {
                if depth + 1 >= TREE_DEPTH {
                    return Err(fmt_err(
                        cur.name,
                        "data",
                        format!(
                            "inner node below the finest level (depth {}) at byte {}",
                            depth + 1,
                            cur.pos
                        ),
                    ));
                }
                let nb = self.push_block(EMPTY_BLOCK);
                self.blocks[block as usize].child[c] = nb;
                self.read_bt_node(cur, nb, depth + 1)?;
                if self.blocks[nb as usize].child.iter().all(|&x| x == UNKNOWN) {
                    return Err(fmt_err(
                        cur.name,
                        "data",
                        format!("inner node without children before byte {}", cur.pos),
                    ));
                }
                // no pruning while reading: the node count must match the header
                self.set_inner_value(block, c);
            }
        }
        Ok(())
    }

    /// Writes the `.bt` file `path`.
    pub fn write_bt_file(&self, path: &Path) -> Result<(), MapError> {
        write_file(path, &self.to_bt_bytes())
    }

    /// Reads the `.bt` file `path` with the sensor model `params` (its clamping bounds become the
    /// leaves' log-odds).
    pub fn read_bt_file(path: &Path, params: OccupancyParams) -> Result<Self, MapError> {
        let bytes = read_file(path)?;
        Self::from_bt_bytes(&bytes, params, &path.display().to_string())
    }

    // ------------------------------------------------------------------------ .ot

    /// The tree as `.ot` bytes (all log-odds kept), OctoMap's `AbstractOcTree::write`.
    pub fn to_ot_bytes(&self) -> Vec<u8> {
        let mut out = header_text(OT_HEADER, self.num_nodes, self.resolution()).into_bytes();
        let (root, v) = self.root();
        if root != UNKNOWN {
            self.write_ot_node(root, v, &mut out);
        }
        out
    }

    fn write_ot_node(&self, link: u32, value: f32, out: &mut Vec<u8>) {
        out.extend_from_slice(&value.to_le_bytes());
        if link == LEAF {
            out.push(0);
            return;
        }
        let blk = &self.blocks[link as usize];
        let mut bits = 0u8;
        for c in 0..8 {
            if blk.child[c] != UNKNOWN {
                bits |= 1 << c;
            }
        }
        out.push(bits);
        for c in 0..8 {
            if blk.child[c] != UNKNOWN {
                self.write_ot_node(blk.child[c], blk.value[c], out);
            }
        }
    }

    /// Reads `.ot` bytes of an `OcTree` (log-odds as stored; `params` is the sensor model for
    /// further updates).
    pub fn from_ot_bytes(
        bytes: &[u8],
        params: OccupancyParams,
        name: &str,
    ) -> Result<Self, MapError> {
        let h = parse_header(bytes, OT_HEADER, name)?;
        let mut tree = OccupancyOcTree::new(h.res, params)?;
        if h.size > 0 {
            let mut cur = Cursor {
                bytes,
                pos: h.data_at,
                name,
            };
            tree.read_ot_node(&mut cur, 0, 0, 0)?;
        }
        if tree.num_nodes as u64 != h.size {
            return Err(fmt_err(
                name,
                "size",
                format!(
                    "header says {} nodes, the data holds {}",
                    h.size, tree.num_nodes
                ),
            ));
        }
        Ok(tree)
    }

    fn read_ot_node(
        &mut self,
        cur: &mut Cursor,
        parent: u32,
        slot: usize,
        depth: u32,
    ) -> Result<(), MapError> {
        let v = cur.take(4)?;
        let value = f32::from_le_bytes([v[0], v[1], v[2], v[3]]);
        if !value.is_finite() {
            return Err(fmt_err(
                cur.name,
                "data",
                format!("log-odds {value} before byte {}", cur.pos),
            ));
        }
        let bits = cur.take(1)?[0];
        self.num_nodes += 1;
        self.blocks[parent as usize].value[slot] = value;
        if bits == 0 {
            self.blocks[parent as usize].child[slot] = LEAF;
            return Ok(());
        }
        if depth >= TREE_DEPTH {
            return Err(fmt_err(
                cur.name,
                "data",
                format!("children below the finest level at byte {}", cur.pos),
            ));
        }
        let nb = self.push_block(EMPTY_BLOCK);
        self.blocks[parent as usize].child[slot] = nb;
        for c in 0..8 {
            if bits & (1 << c) != 0 {
                self.read_ot_node(cur, nb, c, depth + 1)?;
            }
        }
        Ok(())
    }

    /// Writes the `.ot` file `path`.
    pub fn write_ot_file(&self, path: &Path) -> Result<(), MapError> {
        write_file(path, &self.to_ot_bytes())
    }

    /// Reads the `.ot` file `path`.
    pub fn read_ot_file(path: &Path, params: OccupancyParams) -> Result<Self, MapError> {
        let bytes = read_file(path)?;
        Self::from_ot_bytes(&bytes, params, &path.display().to_string())
    }
}

/// One scan of a `.graph` file: end points and sensor origin in the map frame.
#[derive(Debug, Clone, Copy)]
pub struct GraphScan<'a> {
    /// End points, map frame, metres.
    pub points: &'a [[f32; 3]],
    /// Sensor origin, map frame, metres.
    pub origin: [f32; 3],
}

/// OctoMap's `ScanGraph::writeBinary` for scans already in the map frame: each node's pose is
/// the sensor origin with the identity rotation (read them with `graph2tree -g`, which then uses
/// the points as they are and the pose translation as the ray origin). No edges.
pub fn scan_graph_bytes(scans: &[GraphScan]) -> Vec<u8> {
    let n_points: usize = scans.iter().map(|s| s.points.len()).sum();
    let mut out = Vec::with_capacity(8 + scans.len() * 96 + n_points * 28);
    let vec3 = |out: &mut Vec<u8>, v: [f32; 3]| {
        out.extend_from_slice(&3i32.to_le_bytes());
        for c in v {
            out.extend_from_slice(&f64::from(c).to_le_bytes());
        }
    };
    out.extend_from_slice(&(scans.len() as u32).to_le_bytes());
    for (id, s) in scans.iter().enumerate() {
        out.extend_from_slice(&(s.points.len() as u32).to_le_bytes());
        for &p in s.points {
            vec3(&mut out, p);
        }
        vec3(&mut out, s.origin);
        out.extend_from_slice(&4i32.to_le_bytes());
        for q in [1.0f64, 0.0, 0.0, 0.0] {
            out.extend_from_slice(&q.to_le_bytes());
        }
        out.extend_from_slice(&(id as u32).to_le_bytes());
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    out
}

/// Writes a `.graph` file (see [`scan_graph_bytes`]).
pub fn write_scan_graph(path: &Path, scans: &[GraphScan]) -> Result<(), MapError> {
    write_file(path, &scan_graph_bytes(scans))
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), MapError> {
    let io = |error| MapError::Io {
        path: path.display().to_string(),
        error,
    };
    let mut f = std::fs::File::create(path).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    Ok(())
}

fn read_file(path: &Path) -> Result<Vec<u8>, MapError> {
    std::fs::read(path).map_err(|error| MapError::Io {
        path: path.display().to_string(),
        error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::key::OcTreeKey;

    #[test]
    fn bt_bytes_of_one_voxel_by_hand() {
        // One occupied voxel at key (32768, 32768, 32768): the root's child 7 (all high bits set),
        // then child 0 at every level below, the voxel child 0 of the depth-15 node.
        let mut t = OccupancyOcTree::with_resolution(0.5).unwrap();
        t.update_key(OcTreeKey([32768; 3]), true);
        let b = t.to_bt_bytes();
        let text = String::from_utf8_lossy(&b);
        assert!(text.starts_with("# Octomap OcTree binary file\n"));
        assert!(text.contains("\nsize 17\nres 0.5\ndata\n"));
        let data = &b[b.len() - 32..];
        // root: child 7 inner → byte 1 bits 6,7
        assert_eq!(&data[0..2], &[0x00, 0xc0]);
        // depths 1..14: child 0 inner → byte 0 bits 0,1
        for d in 1..15 {
            assert_eq!(&data[2 * d..2 * d + 2], &[0x03, 0x00], "depth {d}");
        }
        // depth 15: child 0 occupied leaf → bit 1
        assert_eq!(&data[30..32], &[0x02, 0x00]);
        let back = OccupancyOcTree::from_bt_bytes(&b, OccupancyParams::default(), "t").unwrap();
        assert_eq!(back.num_nodes(), 17);
        assert_eq!(
            back.search_key(OcTreeKey([32768; 3])).unwrap().0,
            t.lo.clamp_max
        );
    }

    #[test]
    fn bad_headers_name_the_field() {
        let err = |bytes: &[u8], name: &str| {
            OccupancyOcTree::from_bt_bytes(bytes, OccupancyParams::default(), name)
                .unwrap_err()
                .to_string()
        };
        let e = err(b"hello\n", "x.bt");
        assert!(e.contains("x.bt") && e.contains("first line"), "{e}");
        let head = "# Octomap OcTree binary file\n";
        let e = err(
            format!("{head}id ColorOcTree\nsize 0\nres 0.1\ndata\n").as_bytes(),
            "c.bt",
        );
        assert!(e.contains("id") && e.contains("ColorOcTree"), "{e}");
        let e = err(
            format!("{head}id OcTree\nsize 3\nres -1\ndata\n").as_bytes(),
            "r.bt",
        );
        assert!(e.contains("res") && e.contains("-1"), "{e}");
        let e = err(
            format!("{head}id OcTree\nsize 3\nres 0.1\ndata\n\x03").as_bytes(),
            "t.bt",
        );
        assert!(e.contains("truncated"), "{e}");
        // size mismatch: root with one free leaf child is 2 nodes, header says 5
        let e = err(
            format!("{head}id OcTree\nsize 5\nres 0.1\ndata\n\x01\x00").as_bytes(),
            "s.bt",
        );
        assert!(
            e.contains("size") && e.contains('5') && e.contains('2'),
            "{e}"
        );
    }

    #[test]
    fn graph_bytes_layout() {
        let pts = [[1.0f32, 2.0, 3.0]];
        let g = scan_graph_bytes(&[GraphScan {
            points: &pts,
            origin: [0.0, 0.0, 1.5],
        }]);
        // 4 (n) + 4 (npts) + 28 (point) + 28 (trans) + 36 (quat) + 4 (id) + 4 (edges)
        assert_eq!(g.len(), 108);
        assert_eq!(&g[0..4], &1u32.to_le_bytes());
        assert_eq!(&g[12..20], &1.0f64.to_le_bytes());
        assert_eq!(&g[56..64], &1.5f64.to_le_bytes());
    }
}
