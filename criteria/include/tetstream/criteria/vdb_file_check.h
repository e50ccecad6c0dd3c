// tetstream — checks an OpenVDB file's structure before OpenVDB reads it.
//
// OpenVDB's reader trusts every count and length in a file: a truncated or
// damaged .vdb makes it allocate what a garbage length asks for (gigabytes),
// read a blosc chunk past its end, or loop printing warnings. This walks the
// file the way OpenVDB 10's io::File reads it (header, file metadata, grid
// descriptors, and for each float, double, vec3s and vec3d grid its
// metadata, transform, tree topology and leaf buffers) and checks every
// count and length against the bytes that are there, every enumeration
// against its values, and every compressed chunk's declared sizes against
// the node it fills, before a byte is allocated for it. It reads the
// headers only and seeks over the voxel data, so its cost is proportional
// to the number of tree nodes, and its memory to the longest name.
//
// A file it passes is one OpenVDB reads in bounded memory: what is left to
// go wrong is the content of a compressed chunk (zlib and blosc decode into
// buffers of the node's size and report a mismatch) and the values
// (GridSet checks them for NaN and infinity).
//
// What it does not accept, though OpenVDB would: files older than format
// 222 (OpenVDB 3.0, 2014), files written as streams without grid offsets,
// and grids that share another grid's tree (instances).
//
// Thread safety: a pure function of the file.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "tetstream/criteria/grid_set.h"

namespace tetstream {

/// A grid of a checked file, as its descriptor names it.
struct VdbGridEntry {
    std::string name;         ///< the grid's name (unique names keep OpenVDB's suffix stripped)
    std::string value_type;   ///< float, double, vec3s, vec3d, or the type OpenVDB names
    bool supported = false;   ///< one of the four value types tetstream samples; only these are walked
    bool half_float = false;  ///< values stored as 16-bit halves
    std::uint64_t leaves = 0; ///< leaf nodes (supported grids)
};

/// Checks the file at `path`; throws GridError naming the file, the grid
/// and the byte offset of the first thing wrong.
std::vector<VdbGridEntry> check_vdb_file(const std::string& path);

/// The same check over bytes in memory; `label` names them in messages.
std::vector<VdbGridEntry> check_vdb_bytes(std::string_view bytes, const std::string& label);

}  // namespace tetstream
