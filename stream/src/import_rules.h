// tetstream import: what the in-memory import (import_mesh.cpp) and the
// bounded-memory one (import_bounded.cpp) share, so that both make the same
// .tets file of the same mesh: Gmsh's element tables and small sections,
// the rule every input tetrahedron must pass, its place on the Hilbert
// curve, and the list of tags.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "tetstream/core/vertex.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream::detail {

/// A tag's name, by (dimension, tag): Gmsh's $PhysicalNames.
using TagNames = std::map<std::pair<std::uint32_t, std::uint32_t>, std::string>;
/// The physical tag of each Gmsh entity ($Entities, MSH 4.1), by (dimension,
/// entity tag): its first physical group, 0 where it has none.
using EntityPhysicals = std::map<std::pair<int, int>, std::uint32_t>;

/// Nodes of a Gmsh element type; -1 for a type Gmsh does not write.
int gmsh_nodes(int type);
/// The corners import keeps of a Gmsh element type: 4 for tetrahedra, 3
/// for triangles (of any order: corners come first), 0 for the others.
int gmsh_corners(int type);
/// Whether import keeps a Gmsh element: every tetrahedron, a triangle with
/// a physical tag.
bool gmsh_kept(int type, std::uint32_t physical);
/// "gmsh type 11 (tetrahedron10)", for reports.
std::string gmsh_kind(int type);

/// "VTK cell type 24 (quadratic tetra)", for reports.
std::string vtk_kind(int type);
/// The corners import keeps of a VTK cell of `type` with `nodes` nodes: 4
/// for a tetrahedron, 3 for a triangle (linear, quadratic or Lagrange:
/// corners come first), 0 for the others.
int vtk_corners(int type, std::uint64_t nodes);
/// The cell arrays a VTK grid's regions are read from, the first present
/// (tetstream's export, meshio's Gmsh and MEDIT tags, VTK's readers).
inline constexpr const char* kVtkRegionArrays[] = {"region", "gmsh:physical", "medit:ref", "CellEntityIds"};
/// The region array of a VTK grid whose cell arrays are `names`: the
/// first of kVtkRegionArrays there is, or "" for none.
std::string vtk_region_array(const std::vector<std::string>& names);
/// Whether `names` (attribute or cell value names) holds the array `name`
/// already: NAME, or NAME.x for a vector (a later time step of a section).
bool holds_array(const std::vector<std::string>& names, const std::string& name);
/// Room for a cell data array of `components` (1 or 3) values named
/// `name` among the cells' values (OriginTags::cells; NAME.x, .y, .z for
/// three): appended to `names`, or false with `name` appended to
/// `dropped` where a cell cannot hold it (claim_field's rules, at most
/// kMaxCellValues values) or where it is named `region` or `element`, the
/// cell arrays export writes beside the cell values.
bool claim_cell_values(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                       int components);
/// Whether import carries a $ElementData section named `name` of
/// `components` values as cell values: not `element` (the input elements,
/// carried apart), not a name carried or dropped before (a later time
/// step), and with room (claim_cell_values).
bool claim_element_data(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                        int components);
/// Where a .msh's tetrahedra's elementary entities go among the cell
/// values (kGmshEntityCellValue, meshio's name: a .msh and the .vtu meshio
/// writes of it give the same cell values): claimed at the first
/// tetrahedron with one, or given instead by a $ElementData section of the
/// name (what export writes where the values cannot be entities), which
/// then fills the same value.
struct GmshEntitySlot {
    std::ptrdiff_t index = -1;  ///< the cell value, -1 for none (not yet, or no room)
    bool tried = false;         ///< claimed once, carried or not
    bool from_data = false;     ///< a $ElementData section gives them
    /// At a tetrahedron with an entity: whether its entity is carried
    /// (claim_cell_values at the first).
    bool claim(std::vector<std::string>& names, std::vector<std::string>& dropped);
    /// At a $ElementData section named `name`: the first cell value it
    /// fills, or -1 where it is not carried. The first of kGmshEntityCellValue
    /// with one component fills the entities' value; another is claimed
    /// by claim_element_data.
    std::ptrdiff_t claim_section(std::vector<std::string>& names, std::vector<std::string>& dropped,
                                 const std::string& name, int components);
    /// Whether the elements' entities are the values.
    bool from_elements() const { return index >= 0 && !from_data; }
};
/// A VTK cell array import carries: its name, components, and the index of
/// its first value among the cell values.
struct CarriedCellArray {
    std::string name;
    int components = 1;
    std::size_t first = 0;
};
/// The cell arrays of a VTK grid, (name, components) in file order (0
/// components: a type import cannot read), that import carries as cell
/// values: all but the region array (the first of kVtkRegionArrays there
/// is), `element` and a repeated name, while they fit (claim_cell_values,
/// which names the rest in `dropped`).
std::vector<CarriedCellArray> vtk_carried_cell_arrays(const std::vector<std::pair<std::string, int>>& arrays,
                                                      std::vector<std::string>& names,
                                                      std::vector<std::string>& dropped);
/// Value of attribute `name` in the XML tag that starts at byte `tag` of
/// `data`, or "".
std::string xml_attribute_value(const std::string& data, std::size_t tag, const std::string& name);
/// A VTK XML data type ("Float32", "Int64", ...): its bytes (0 for a type
/// import does not read) and its value at `p`, little-endian, as a double.
struct VtkType {
    int bytes = 0;
    double (*value)(const char* p) = nullptr;
};
VtkType vtk_type(const std::string& name);

/// $Entities and $PhysicalNames of `path`: `data` is the section after its
/// name's line, from byte `base` of the file, up to its end line. Failures
/// name the byte.
void read_gmsh_entities(const std::string& path, std::string data, std::uint64_t base, bool binary,
                        EntityPhysicals& physicals);
void read_gmsh_physical_names(const std::string& path, std::string data, std::uint64_t base, TagNames& names);

/// The header of a $NodeData or $ElementData section: its name (the first
/// string tag), the components and the count (integer tags 2 and 3).
struct GmshDataHeader {
    std::string name = "field";
    int components = 1;
    std::uint64_t count = 0;
};
/// The ASCII header of a `kind` section in `data` (from after its name's
/// line to where its values begin), from byte `base` of `path`; a count
/// above `most` (what the file could hold) is refused.
GmshDataHeader read_gmsh_data_header(const std::string& path, std::string data, std::uint64_t base,
                                     const std::string& kind, std::uint64_t most);

/// Room for a point data array of `components` (1 or 3) values named
/// `name` (NAME.x, .y, .z for three) among the vertices' attributes:
/// appended to `names`, or false with `name` appended to `dropped` where
/// a vertex cannot hold it (at most four values, names of at most 31
/// bytes, each once).
bool claim_field(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                 int components);

/// Why `v` cannot be node `node`'s level (empty where it can).
std::string level_problem(double v, std::uint64_t node);

/// The report's counts of what was read, and progress's note of it; a
/// FormatError naming the other cells where there is no tetrahedron.
void report_read(const ImportOptions& options, std::uint64_t nodes, std::uint64_t tets,
                 const std::map<std::string, std::uint64_t>& other,
                 const std::map<std::string, std::uint64_t>& high_order, double seconds, ImportReport& report);

/// The rule every input tetrahedron passes: a FormatError naming `path`
/// and `element` where it is degenerate or too small for its leaves to keep
/// normal doubles. Returns true where it is negatively oriented (the caller
/// swaps its corners 2 and 3).
bool check_input_tet(const std::string& path, std::uint64_t element, const std::array<const Vec3*, 4>& corners);

/// The tetrahedron's place on the Hilbert curve: its centroid within the
/// bounding box [lo, hi] of the file's nodes, 21 bits an axis.
std::uint64_t centroid_key(const std::array<const Vec3*, 4>& corners, const Vec3& lo, const Vec3& hi);

/// The header's tags: every name given, and every region and boundary tag
/// used, by (dimension, tag).
std::vector<TagName> tag_list(const TagNames& names, const std::set<std::uint32_t>& regions,
                              const std::set<std::uint32_t>& boundaries);

/// import_mesh with a memory bound (import_bounded.cpp).
ImportReport import_mesh_bounded(const ImportOptions& options);

}  // namespace tetstream::detail
