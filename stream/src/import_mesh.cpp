// tetstream import: Gmsh MSH 4.1 / 2.2 (ASCII and binary), MEDIT .mesh
// (ASCII) and VTK .vtu (ASCII, inline base64, appended raw or base64,
// zlib-compressed or not) into a .tets file whose
// chunks follow a Hilbert curve; see mesh_jobs.h. Format notes in
// docs/format.md and shared/reference/formats.md.
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <unordered_map>

#include "file_extension.h"
#include "import_rules.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/printable.h"
#include "tetstream/core/refine_limits.h"
#include "tetstream/core/topology.h"
#include "tetstream/stream/mesh_chunker.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/progress.h"
#include "vtk_binary.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;

/// Why coordinate `c` is refused (is_coordinate_in_range).
std::string out_of_range(double c) {
    char text[160];
    if (!std::isfinite(c))
        std::snprintf(text, sizeof text, " has a non-finite coordinate");
    else
        std::snprintf(text, sizeof text, " has coordinate %.6g, beyond tetstream's +-%.0e (rescale the mesh)", c,
                      kLargestCoordinate);
    return text;
}

/// The whole input file, with a cursor and error messages that name the
/// line (text) or byte (binary) where something is wrong.
class Source {
public:
    /// A source that only names the file (for messages), reading nothing.
    static Source named(std::string path) { return Source(std::move(path), 0); }
    explicit Source(std::string path) : path_(std::move(path)) {
        std::ifstream in(path_, std::ios::binary);
        if (!in) throw IoError(path_ + ": cannot open: " + std::strerror(errno));
        data_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        if (in.bad()) throw IoError(path_ + ": read failed");
    }
    const std::string& path() const { return path_; }
    std::size_t pos = 0;
    const std::string& data() const { return data_; }
    bool at_end() {
        skip_space();
        return pos >= data_.size();
    }

    /// A section of the file held in `data`, which begins at byte `base`
    /// (the bounded-memory import's small sections): messages name bytes.
    Source(std::string path, std::string data, std::uint64_t base)
        : path_(std::move(path)), data_(std::move(data)), base_(base), window_(true) {}

    [[noreturn]] void fail(const std::string& raw_what, bool binary = false) const {
        // The message may quote the file's bytes: shown escaped, never raw
        // to a terminal.
        const std::string what = printable(raw_what);
        if (binary || window_) throw FormatError(path_ + ": byte " + std::to_string(base_ + pos) + ": " + what);
        const std::size_t line =
            1 + static_cast<std::size_t>(std::count(
                    data_.begin(), data_.begin() + static_cast<std::ptrdiff_t>(std::min(pos, data_.size())), '\n'));
        throw FormatError(path_ + ": line " + std::to_string(line) + ": " + what);
    }

    void skip_space() {
        while (pos < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos])))
            ++pos;
    }
    /// Skips white space and '#' comments (MEDIT).
    void skip_space_and_comments() {
        while (true) {
            skip_space();
            if (pos < data_.size() && data_[pos] == '#') {
                while (pos < data_.size() && data_[pos] != '\n')
                    ++pos;
                continue;
            }
            return;
        }
    }
    std::string word() {
        skip_space();
        const std::size_t start = pos;
        while (pos < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos])))
            ++pos;
        if (start == pos) fail("unexpected end of file");
        return data_.substr(start, pos - start);
    }
    template <class T>
    T number(const char* what) {
        skip_space();
        const char* first = data_.data() + pos;
        const char* last = data_.data() + data_.size();
        T v{};
        if constexpr (std::is_floating_point_v<T>) {
            // from_chars for double is available in GCC 11+.
            auto [p, ec] = std::from_chars(first, last, v);
            if (ec != std::errc() || p == first) fail(std::string("expected ") + what);
            pos += static_cast<std::size_t>(p - first);
        } else {
            if (first != last && *first == '+') ++first, ++pos;
            auto [p, ec] = std::from_chars(first, last, v);
            if (ec != std::errc() || p == first) fail(std::string("expected ") + what);
            pos += static_cast<std::size_t>(p - first);
        }
        return v;
    }
    template <class T>
    T binary(const char* what) {
        if (data_.size() - std::min(pos, data_.size()) < sizeof(T))
            fail(std::string("truncated reading ") + what, true);
        T v;
        std::memcpy(&v, data_.data() + pos, sizeof v);
        pos += sizeof v;
        return v;
    }
    /// Consumes the rest of the current line (after binary data, the newline).
    void end_line() {
        while (pos < data_.size() && data_[pos] != '\n')
            ++pos;
        if (pos < data_.size()) ++pos;
    }
    /// A name in double quotes ($PhysicalNames), without them.
    std::string quoted(const char* what) {
        skip_space();
        if (pos >= data_.size() || data_[pos] != '"') fail(std::string("expected ") + what + " in double quotes");
        const std::size_t close = data_.find('"', pos + 1);
        if (close == std::string::npos || data_.find('\n', pos) < close)
            fail(std::string(what) + " has no closing quote");
        std::string name = data_.substr(pos + 1, close - pos - 1);
        pos = close + 1;
        return name;
    }
    void expect(const std::string& token) {
        const std::string w = word();
        if (w != token) fail("expected '" + token + "', found '" + w.substr(0, 40) + "'");
    }
    /// Moves past the next occurrence of `token` (skipping an unknown section).
    void skip_past(const std::string& token) {
        const std::size_t at = data_.find(token, pos);
        if (at == std::string::npos) fail("missing '" + token + "'");
        pos = at + token.size();
    }

private:
    Source(std::string path, int) : path_(std::move(path)) {}
    std::string path_;
    std::string data_;
    std::uint64_t base_ = 0;
    bool window_ = false;
};

struct RawMesh {
    std::vector<Vec3> nodes;
    std::vector<std::array<std::uint64_t, 4>> tets;  ///< node indices
    std::vector<std::uint64_t> tet_tags;             ///< the file's element number: messages, provenance
    std::vector<std::uint32_t> tet_regions;          ///< 0: none
    std::vector<std::array<std::uint64_t, 3>> triangles;  ///< tagged triangles (boundaries), node indices
    std::vector<std::uint32_t> triangle_tags;
    std::vector<std::uint64_t> triangle_elements;                          ///< for messages
    detail::TagNames names;
    std::map<std::string, std::uint64_t> other;                            ///< skipped cells by kind
    std::map<std::string, std::uint64_t> high_order;                       ///< kept by their corners, by kind
    /// Point data: at most kMaxVertexAttributes values a node, named; a
    /// vector field's components are NAME.x, NAME.y, NAME.z.
    std::vector<std::string> field_names;
    std::vector<std::array<double, kMaxVertexAttributes>> fields;  ///< a node's values (empty: no fields)
    std::vector<std::string> dropped_fields;                       ///< beyond the values a vertex holds
    std::vector<std::string> dropped_cell_data;                    ///< cell arrays and element data not carried
    /// Cell data: at most kMaxCellValues values a tetrahedron, named as
    /// the fields are; tetrahedron t's values from t * cell_names.size()
    /// (empty: no cell data), as many as it has, not kMaxCellValues.
    std::vector<std::string> cell_names;
    std::vector<double> cell_values;
    std::vector<std::uint32_t> levels;                             ///< a node's level (empty: all 0)
    /// A .msh's tetrahedra's elementary entities (empty: none carried, or
    /// a $ElementData section gives them), kept apart from `cell_values`
    /// so that a mesh with no other cell data holds none.
    detail::GmshEntitySlot entity;
    std::vector<std::int32_t> entities;

    /// Room for `components` more values a node, named `name` (with .x, .y,
    /// .z for three); false (and the name noted) if a vertex cannot hold them.
    bool add_field(const std::string& name, int components) {
        if (!detail::claim_field(field_names, dropped_fields, name, components)) return false;
        fields.resize(nodes.size());
        return true;
    }

    void add_tet(const std::array<std::uint64_t, 4>& v, std::uint64_t element, std::uint32_t region) {
        tets.push_back(v);
        tet_tags.push_back(element);
        tet_regions.push_back(region);
    }
    void add_triangle(const std::array<std::uint64_t, 3>& v, std::uint64_t element, std::uint32_t tag) {
        triangles.push_back(v);
        triangle_tags.push_back(tag);
        triangle_elements.push_back(element);
    }
};

/// A region or boundary tag as the file gives it: 0 or below is none
/// (MEDIT's reference 0; Gmsh tags are positive), above 2^31 - 1 refused.
std::uint32_t tag_value(Source& src, long long v, const char* what, bool binary = false) {
    if (v > 0x7FFFFFFFLL) src.fail(std::string(what) + " " + std::to_string(v) + " is above 2^31 - 1", binary);
    return v > 0 ? static_cast<std::uint32_t>(v) : 0;
}

using detail::EntityPhysicals;

void read_entities(Source& src, bool binary, EntityPhysicals& physicals) {
    if (binary) src.end_line();
    std::uint64_t counts[4];
    for (auto& c : counts) {
        c = binary ? src.binary<std::uint64_t>("entity count") : src.number<std::uint64_t>("entity count");
        if (c > src.data().size()) src.fail("entity count exceeds the file", binary);
    }
    for (int dim = 0; dim < 4; ++dim)
        for (std::uint64_t e = 0; e < counts[dim]; ++e) {
            const int tag = binary ? src.binary<std::int32_t>("entity tag") : src.number<int>("entity tag");
            for (int k = 0; k < (dim == 0 ? 3 : 6); ++k)
                binary ? (void)src.binary<double>("entity box") : (void)src.number<double>("entity box");
            auto list = [&](const char* what) {
                const std::uint64_t n = binary ? src.binary<std::uint64_t>(what) : src.number<std::uint64_t>(what);
                if (n > src.data().size()) src.fail(std::string(what) + " exceeds the file", binary);
                std::vector<long long> v(n);
                for (auto& x : v)
                    x = binary ? src.binary<std::int32_t>(what) : src.number<long long>(what);
                return v;
            };
            const std::vector<long long> groups = list("physical tags");
            physicals[{dim, tag}] = groups.empty() ? 0 : tag_value(src, std::llabs(groups[0]), "physical tag", binary);
            if (dim > 0) list("bounding entities");
        }
    if (binary) src.end_line();
}

void read_physical_names(Source& src, detail::TagNames& names) {
    const auto n = src.number<std::uint64_t>("physical name count");
    if (n > src.data().size()) src.fail("physical name count exceeds the file");
    for (std::uint64_t i = 0; i < n; ++i) {
        const int dim = src.number<int>("physical dimension");
        const std::uint32_t tag = tag_value(src, src.number<long long>("physical tag"), "physical tag");
        std::string name = src.quoted("a physical name");
        if (name.size() > kMaxTagNameBytes)
            src.fail("physical name longer than " + std::to_string(kMaxTagNameBytes) + " bytes");
        if ((dim == 2 || dim == 3) && tag) names[{std::uint32_t(dim), tag}] = std::move(name);
    }
}

}  // namespace

namespace detail {

/// The corners of a Gmsh element type import keeps: 4 for tetrahedra, 3
/// for triangles, 0 for the others. Second- and third-order tetrahedra and
/// triangles (types 11, 29; 9, 21) list their corners first, as the
/// first-order ones do: they are kept by their corners.
int gmsh_corners(int type) {
    return type == 4 || type == 11 || type == 29 ? 4 : type == 2 || type == 9 || type == 21 ? 3 : 0;
}

/// Whether import keeps a Gmsh element: every tetrahedron, a triangle with
/// a physical tag.
bool gmsh_kept(int type, std::uint32_t physical) {
    const int corners = gmsh_corners(type);
    return corners == 4 || (corners == 3 && physical);
}

/// Nodes of Gmsh element types (the ones Gmsh writes for meshes).
int gmsh_nodes(int type) {
    static const std::map<int, int> n{
        {1, 2},   {2, 3},   {3, 4},   {4, 4},  {5, 8},  {6, 6},   {7, 5},   {8, 3},   {9, 6},   {10, 9},  {11, 10},
        {12, 27}, {13, 18}, {14, 14}, {15, 1}, {16, 8}, {17, 20}, {18, 15}, {19, 13}, {20, 9},  {21, 10}, {22, 12},
        {23, 15}, {24, 15}, {25, 21}, {26, 4}, {27, 5}, {28, 6},  {29, 20}, {30, 35}, {31, 56}, {92, 64}, {93, 125}};
    auto it = n.find(type);
    return it == n.end() ? -1 : it->second;
}
std::string gmsh_kind(int type) {
    static const std::map<int, std::string> name{
        {1, "line"},   {2, "triangle"},    {3, "quadrangle"},    {4, "tetrahedron"}, {5, "hexahedron"},
        {6, "prism"},  {7, "pyramid"},     {8, "line3"},         {9, "triangle6"},   {11, "tetrahedron10"},
        {15, "point"}, {21, "triangle10"}, {29, "tetrahedron20"}};
    auto it = name.find(type);
    return "gmsh type " + std::to_string(type) + (it == name.end() ? "" : " (" + it->second + ")");
}

std::string vtk_kind(int type) {
    static const std::map<int, std::string> name{{1, "vertex"},
                                                 {3, "line"},
                                                 {5, "triangle"},
                                                 {9, "quad"},
                                                 {10, "tetra"},
                                                 {12, "hexahedron"},
                                                 {13, "wedge"},
                                                 {14, "pyramid"},
                                                 {22, "quadratic triangle"},
                                                 {24, "quadratic tetra"},
                                                 {25, "quadratic hexahedron"},
                                                 {69, "Lagrange triangle"},
                                                 {71, "Lagrange tetrahedron"}};
    auto it = name.find(type);
    return "VTK cell type " + std::to_string(type) + (it == name.end() ? "" : " (" + it->second + ")");
}

int vtk_corners(int type, std::uint64_t nodes) {
    // Quadratic (24, 22) and Lagrange (71, 69) cells list their corners
    // first: they are kept by their corners.
    if ((type == 10 && nodes == 4) || (type == 24 && nodes == 10) || (type == 71 && nodes >= 10)) return 4;
    if ((type == 5 && nodes == 3) || (type == 22 && nodes == 6) || (type == 69 && nodes >= 6)) return 3;
    return 0;
}

std::string vtk_region_array(const std::vector<std::string>& names) {
    for (const char* r : kVtkRegionArrays)
        if (std::find(names.begin(), names.end(), r) != names.end()) return r;
    return "";
}

std::string xml_attribute_value(const std::string& data, std::size_t tag, const std::string& name) {
    const std::size_t end = data.find('>', tag);
    const std::string key = " " + name + "=\"";
    const std::size_t at = data.find(key, tag);
    if (at == std::string::npos || at > end) return "";
    const std::size_t close = data.find('"', at + key.size());
    return data.substr(at + key.size(), close - at - key.size());
}

namespace {
template <class T>
double vtk_as(const char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
}
}  // namespace

VtkType vtk_type(const std::string& name) {
    static const std::map<std::string, VtkType> types{
        {"Float64", {8, vtk_as<double>}},     {"Float32", {4, vtk_as<float>}},
        {"Int64", {8, vtk_as<std::int64_t>}}, {"UInt64", {8, vtk_as<std::uint64_t>}},
        {"Int32", {4, vtk_as<std::int32_t>}}, {"UInt32", {4, vtk_as<std::uint32_t>}},
        {"Int16", {2, vtk_as<std::int16_t>}}, {"UInt16", {2, vtk_as<std::uint16_t>}},
        {"Int8", {1, vtk_as<std::int8_t>}},   {"UInt8", {1, vtk_as<std::uint8_t>}}};
    const auto it = types.find(name);
    return it == types.end() ? VtkType{} : it->second;
}

}  // namespace detail

namespace {

using detail::gmsh_corners;
using detail::gmsh_kept;
using detail::gmsh_kind;
using detail::gmsh_nodes;

/// Keeps a Gmsh element gmsh_kept() takes: a tetrahedron in its region
/// (with its elementary `entity`, where the file gives one), a triangle
/// with a physical tag as a boundary; `v` its corners.
void keep_element(RawMesh& mesh, int type, const std::array<std::uint64_t, 4>& v, std::uint64_t element,
                  std::uint32_t physical, std::optional<std::int32_t> entity) {
    if (gmsh_corners(type) == 4) {
        mesh.add_tet(v, element, physical);
        if (entity && mesh.entity.claim(mesh.cell_names, mesh.dropped_cell_data)) {
            mesh.entities.resize(mesh.tets.size() - 1);  // 0: a tetrahedron the file gives none
            mesh.entities.push_back(*entity);
        }
    } else
        mesh.add_triangle({v[0], v[1], v[2]}, element, physical);
    if (type != 4 && type != 2) mesh.high_order[gmsh_kind(type)] += 1;
}

class NodeIndex {
public:
    void add(Source& src, std::uint64_t tag, RawMesh& mesh, const Vec3& x, bool binary) {
        for (double c : x)
            if (!is_coordinate_in_range(c)) src.fail("node " + std::to_string(tag) + out_of_range(c), binary);
        if (!index_.try_emplace(tag, mesh.nodes.size()).second)
            src.fail("node tag " + std::to_string(tag) + " appears twice", binary);
        mesh.nodes.push_back(x);
    }
    /// The node of `tag`, for point data; fails naming the section.
    std::uint64_t node(Source& src, std::uint64_t tag, const std::string& section, bool binary) const {
        auto it = index_.find(tag);
        if (it == index_.end())
            src.fail(section + " gives a value for node " + std::to_string(tag) + ", which is not defined", binary);
        return it->second;
    }
    std::uint64_t find(Source& src, std::uint64_t tag, std::uint64_t element, bool binary) const {
        auto it = index_.find(tag);
        if (it == index_.end())
            src.fail("element " + std::to_string(element) + " refers to node " + std::to_string(tag) +
                         ", which is not defined",
                     binary);
        return it->second;
    }

private:
    std::unordered_map<std::uint64_t, std::uint64_t> index_;
};

/// Whole numbers a level can be, or a failure naming the node.
std::uint32_t level_value(Source& src, double v, std::uint64_t node, bool binary) {
    if (const std::string problem = detail::level_problem(v, node); !problem.empty()) src.fail(problem, binary);
    return static_cast<std::uint32_t>(v);
}

using DataHeader = detail::GmshDataHeader;

/// The header of a $NodeData or $ElementData section; a count above
/// `most` (what the file could hold) is refused.
DataHeader read_data_header(Source& src, const std::string& kind, std::uint64_t most) {
    DataHeader h;
    const int strings = src.number<int>("string tag count");
    for (int i = 0; i < strings; ++i) {
        src.skip_space();
        const bool quoted = src.pos < src.data().size() && src.data()[src.pos] == '"';
        std::string tag = quoted ? src.quoted(("a " + kind + " name").c_str()) : src.word();
        if (i == 0) h.name = tag;
    }
    const int reals = src.number<int>("real tag count");
    for (int i = 0; i < reals; ++i)
        src.number<double>("real tag");
    const int integers = src.number<int>("integer tag count");
    if (integers < 3 || integers > 16)
        src.fail(kind + " '" + h.name + "' has " + std::to_string(integers) + " integer tags (3 to 16)");
    std::vector<long long> ints(static_cast<std::size_t>(integers));
    for (auto& v : ints)
        v = src.number<long long>("integer tag");
    if (ints[1] < 1 || ints[1] > 9 || ints[2] < 0 || std::uint64_t(ints[2]) > most)
        src.fail(kind + " '" + h.name + "': its integer tags must give the components (1..9) and the count");
    h.components = static_cast<int>(ints[1]);
    h.count = static_cast<std::uint64_t>(ints[2]);
    return h;
}

/// A $ElementData section carried as cell values: its values with their
/// element tags, as read, the first cell value they fill and their
/// components.
struct ElementColumn {
    std::size_t first = 0;
    int components = 1;
    std::vector<std::pair<std::uint64_t, std::array<double, 3>>> values;
};

/// An $ElementData section: the one named `element` (what export writes:
/// each element's input element, the old-to-new map) into `element_of`,
/// by element tag; one carried as cell values into `columns`
/// (GmshEntitySlot::claim_section: the first `gmsh:geometrical` as the
/// tetrahedra's entities, or one of 1 or 3 components a cell has room
/// for); any other is skipped.
void read_element_data(Source& src, bool binary, std::unordered_map<std::uint64_t, std::uint64_t>& element_of,
                       std::vector<ElementColumn>& columns, RawMesh& mesh) {
    const DataHeader h = read_data_header(src, "$ElementData", src.data().size());
    const bool is_element = h.name == "element" && h.components == 1 && element_of.empty();
    const std::ptrdiff_t first =
        mesh.entity.claim_section(mesh.cell_names, mesh.dropped_cell_data, h.name, h.components);
    ElementColumn* column = nullptr;
    if (first >= 0) column = &columns.emplace_back(ElementColumn{std::size_t(first), h.components, {}});
    const std::string section = "$ElementData '" + h.name + "'";
    if (binary) src.end_line();
    for (std::uint64_t i = 0; i < h.count; ++i) {
        const std::uint64_t tag = binary ? static_cast<std::uint64_t>(src.binary<std::int32_t>("element tag"))
                                         : src.number<std::uint64_t>("element tag");
        if (column) column->values.push_back({tag, {}});
        for (int c = 0; c < h.components; ++c) {
            const double v = binary ? src.binary<double>("value") : src.number<double>("value");
            if (column) {
                if (!std::isfinite(v))
                    src.fail(section + ": element " + std::to_string(tag) + " has a non-finite value", binary);
                column->values.back().second[std::size_t(c)] = v;
            }
            if (!is_element) continue;
            if (!(v >= 0 && v <= 9007199254740992.0 && v == std::floor(v)))
                src.fail("$ElementData 'element': element " + std::to_string(tag) + " has " + std::to_string(v) +
                             ", not an element number",
                         binary);
            element_of[tag] = static_cast<std::uint64_t>(v);
        }
    }
    if (binary) src.end_line();
}

/// Each tetrahedron's cell values from the $ElementData columns, by its
/// element tag (0 where a section does not list it; a tag listed twice,
/// its last values).
void join_element_columns(std::vector<ElementColumn>& columns, RawMesh& mesh) {
    if (columns.empty()) return;
    const std::size_t stride = mesh.cell_names.size();  // every section's names claimed
    mesh.cell_values.assign(mesh.tets.size() * stride, 0.0);
    const auto by_tag = [](const auto& a, const auto& b) { return a.first < b.first; };
    for (ElementColumn& column : columns) {
        auto& values = column.values;
        std::stable_sort(values.begin(), values.end(), by_tag);
        for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
            auto it = std::upper_bound(values.begin(), values.end(),
                                       std::make_pair(mesh.tet_tags[t], std::array<double, 3>{}), by_tag);
            if (it == values.begin() || (--it)->first != mesh.tet_tags[t]) continue;
            for (int c = 0; c < column.components; ++c)
                mesh.cell_values[t * stride + column.first + std::size_t(c)] = it->second[std::size_t(c)];
        }
        values = {};
    }
}

/// A $NodeData section (Gmsh 2.2 and 4.1 alike): its name, time and
/// counts in ASCII, then a node tag (int in binary) and its values per
/// node. `level` gives the nodes' levels; another name is a field of 1 or
/// 3 components; a name already read (a later time step) is skipped.
void read_node_data(Source& src, bool binary, const NodeIndex& nodes, RawMesh& mesh) {
    const DataHeader h = read_data_header(src, "$NodeData", src.data().size());
    const std::string& name = h.name;
    const int components = h.components;
    const std::uint64_t count = h.count;
    const std::string section = "$NodeData '" + name + "'";
    const bool seen = detail::holds_array(mesh.field_names, name) || (name == "level" && !mesh.levels.empty());
    const bool is_level = name == "level" && components == 1;
    const std::size_t first = mesh.field_names.size();
    const bool kept = !seen && (is_level || mesh.add_field(name, components));
    if (is_level && kept) mesh.levels.assign(mesh.nodes.size(), 0);
    if (binary) src.end_line();
    for (std::uint64_t i = 0; i < count; ++i) {
        const std::uint64_t tag = binary ? static_cast<std::uint64_t>(src.binary<std::int32_t>("node tag"))
                                         : src.number<std::uint64_t>("node tag");
        const std::uint64_t n = kept ? nodes.node(src, tag, section, binary) : 0;
        for (int c = 0; c < components; ++c) {
            const double v = binary ? src.binary<double>("value") : src.number<double>("value");
            if (!kept) continue;
            if (!std::isfinite(v))
                src.fail(section + ": node " + std::to_string(tag) + " has a non-finite value", binary);
            if (is_level)
                mesh.levels[n] = level_value(src, v, tag, binary);
            else
                mesh.fields[n][first + std::size_t(c)] = v;
        }
    }
    if (binary) src.end_line();
}

void read_msh(Source& src, RawMesh& mesh) {
    src.expect("$MeshFormat");
    const std::string version = src.word();
    const int file_type = src.number<int>("file type");
    const int data_size = src.number<int>("data size");
    if (version != "4.1" && version != "2.2" && version != "2.1" && version != "2")
        src.fail("MSH version " + version + " is not supported (4.1 and 2.2 are)");
    if (data_size != 8) src.fail("data size " + std::to_string(data_size) + " is not supported (8)");
    const bool binary = file_type == 1;
    const bool v4 = version == "4.1";
    if (binary) {
        src.end_line();
        if (src.binary<std::int32_t>("endianness check") != 1)
            src.fail("binary file of the other endianness is not supported", true);
        src.end_line();
    }
    src.expect("$EndMeshFormat");
    NodeIndex nodes;
    EntityPhysicals physicals;
    std::unordered_map<std::uint64_t, std::uint64_t> element_of;  // $ElementData 'element', by element tag
    std::vector<ElementColumn> columns;                           // the other $ElementData carried
    bool have_nodes = false, have_elements = false;
    while (!src.at_end()) {
        const std::string section = src.word();
        if (section.empty() || section[0] != '$') src.fail("expected a section, found '" + section.substr(0, 40) + "'");
        if (section == "$PhysicalNames") {
            read_physical_names(src, mesh.names);
            src.expect("$EndPhysicalNames");
        } else if (section == "$NodeData") {
            if (!have_nodes) src.fail("$NodeData before $Nodes");
            read_node_data(src, binary, nodes, mesh);
            src.expect("$EndNodeData");
        } else if (section == "$ElementData") {
            read_element_data(src, binary, element_of, columns, mesh);
            src.expect("$EndElementData");
        } else if (section == "$Entities" && v4) {
            read_entities(src, binary, physicals);
            src.expect("$EndEntities");
        } else if (section == "$Nodes") {
            have_nodes = true;
            if (v4) {
                std::uint64_t blocks, count;
                if (binary) {
                    src.end_line();
                    blocks = src.binary<std::uint64_t>("node block count");
                    count = src.binary<std::uint64_t>("node count");
                    src.binary<std::uint64_t>("min tag");
                    src.binary<std::uint64_t>("max tag");
                } else {
                    blocks = src.number<std::uint64_t>("node block count");
                    count = src.number<std::uint64_t>("node count");
                    src.number<std::uint64_t>("min tag");
                    src.number<std::uint64_t>("max tag");
                }
                if (count > src.data().size()) src.fail("node count " + std::to_string(count) + " exceeds the file");
                mesh.nodes.reserve(count);
                for (std::uint64_t b = 0; b < blocks; ++b) {
                    int dim, parametric;
                    std::uint64_t n;
                    if (binary) {
                        dim = src.binary<std::int32_t>("entity dimension");
                        src.binary<std::int32_t>("entity tag");
                        parametric = src.binary<std::int32_t>("parametric");
                        n = src.binary<std::uint64_t>("nodes in block");
                    } else {
                        dim = src.number<int>("entity dimension");
                        src.number<int>("entity tag");
                        parametric = src.number<int>("parametric");
                        n = src.number<std::uint64_t>("nodes in block");
                    }
                    if (n > src.data().size())
                        src.fail("node block of " + std::to_string(n) + " exceeds the file", binary);
                    std::vector<std::uint64_t> tags(n);
                    for (auto& t : tags)
                        t = binary ? src.binary<std::uint64_t>("node tag") : src.number<std::uint64_t>("node tag");
                    const int extra = parametric ? std::max(0, std::min(dim, 3)) : 0;
                    for (std::uint64_t i = 0; i < n; ++i) {
                        Vec3 x;
                        for (auto& c : x)
                            c = binary ? src.binary<double>("coordinate") : src.number<double>("coordinate");
                        for (int e = 0; e < extra; ++e)
                            binary ? (void)src.binary<double>("parameter") : (void)src.number<double>("parameter");
                        nodes.add(src, tags[i], mesh, x, binary);
                    }
                }
            } else {
                const auto count = src.number<std::uint64_t>("node count");
                if (count > src.data().size()) src.fail("node count exceeds the file");
                if (binary) src.end_line();
                for (std::uint64_t i = 0; i < count; ++i) {
                    std::uint64_t tag;
                    Vec3 x;
                    if (binary) {
                        tag = static_cast<std::uint64_t>(src.binary<std::int32_t>("node tag"));
                        for (auto& c : x)
                            c = src.binary<double>("coordinate");
                    } else {
                        tag = src.number<std::uint64_t>("node tag");
                        for (auto& c : x)
                            c = src.number<double>("coordinate");
                    }
                    nodes.add(src, tag, mesh, x, binary);
                }
            }
            src.expect("$EndNodes");
        } else if (section == "$Elements") {
            have_elements = true;
            if (!have_nodes) src.fail("$Elements before $Nodes");
            if (v4) {
                std::uint64_t blocks;
                if (binary) {
                    src.end_line();
                    blocks = src.binary<std::uint64_t>("element block count");
                    src.binary<std::uint64_t>("element count");
                    src.binary<std::uint64_t>("min tag");
                    src.binary<std::uint64_t>("max tag");
                } else {
                    blocks = src.number<std::uint64_t>("element block count");
                    src.number<std::uint64_t>("element count");
                    src.number<std::uint64_t>("min tag");
                    src.number<std::uint64_t>("max tag");
                }
                for (std::uint64_t b = 0; b < blocks; ++b) {
                    int type, dim, entity;
                    std::uint64_t n;
                    if (binary) {
                        dim = src.binary<std::int32_t>("entity dimension");
                        entity = src.binary<std::int32_t>("entity tag");
                        type = src.binary<std::int32_t>("element type");
                        n = src.binary<std::uint64_t>("elements in block");
                    } else {
                        dim = src.number<int>("entity dimension");
                        entity = src.number<int>("entity tag");
                        type = src.number<int>("element type");
                        n = src.number<std::uint64_t>("elements in block");
                    }
                    const auto physical = physicals.find({dim, entity});
                    const std::uint32_t region = physical == physicals.end() ? 0 : physical->second;
                    const bool kept = gmsh_kept(type, region);
                    if (!kept) mesh.other[gmsh_kind(type)] += n;
                    const int per = gmsh_nodes(type);
                    if (per < 0) src.fail("unknown element type " + std::to_string(type), binary);
                    if (n > src.data().size()) src.fail("element block exceeds the file", binary);
                    for (std::uint64_t e = 0; e < n; ++e) {
                        const std::uint64_t tag = binary ? src.binary<std::uint64_t>("element tag")
                                                         : src.number<std::uint64_t>("element tag");
                        std::array<std::uint64_t, 4> v{};
                        for (int k = 0; k < per; ++k) {
                            const std::uint64_t node =
                                binary ? src.binary<std::uint64_t>("node") : src.number<std::uint64_t>("node");
                            if (kept && k < 4) v[k] = nodes.find(src, node, tag, binary);
                        }
                        if (kept) keep_element(mesh, type, v, tag, region, entity);
                    }
                }
            } else {
                const auto count = src.number<std::uint64_t>("element count");
                if (binary) {
                    src.end_line();
                    for (std::uint64_t done = 0; done < count;) {
                        const int type = src.binary<std::int32_t>("element type");
                        const auto n = static_cast<std::uint64_t>(src.binary<std::int32_t>("elements in block"));
                        const int ntags = src.binary<std::int32_t>("tag count");
                        const int per = gmsh_nodes(type);
                        if (per < 0) src.fail("unknown element type " + std::to_string(type), true);
                        if (n == 0 || n > count - done || ntags < 0) src.fail("bad element block header", true);
                        for (std::uint64_t e = 0; e < n; ++e) {
                            const auto tag = static_cast<std::uint64_t>(src.binary<std::int32_t>("element tag"));
                            std::uint32_t physical = 0;  // the first tag
                            std::optional<std::int32_t> entity;  // the second
                            for (int t = 0; t < ntags; ++t) {
                                const std::int32_t value = src.binary<std::int32_t>("element tag list");
                                if (t == 0) physical = tag_value(src, value, "physical tag", true);
                                if (t == 1)
                                    entity = static_cast<std::int32_t>(tag_value(src, value, "elementary tag", true));
                            }
                            const bool kept = gmsh_kept(type, physical);
                            std::array<std::uint64_t, 4> v{};
                            for (int k = 0; k < per; ++k) {
                                const auto node = static_cast<std::uint64_t>(src.binary<std::int32_t>("node"));
                                if (kept && k < 4) v[k] = nodes.find(src, node, tag, true);
                            }
                            if (kept)
                                keep_element(mesh, type, v, tag, physical, entity);
                            else
                                mesh.other[gmsh_kind(type)] += 1;
                        }
                        done += n;
                    }
                } else {
                    for (std::uint64_t e = 0; e < count; ++e) {
                        const auto tag = src.number<std::uint64_t>("element tag");
                        const int type = src.number<int>("element type");
                        const int ntags = src.number<int>("tag count");
                        std::uint32_t physical = 0;  // the first tag
                        std::optional<std::int32_t> entity;  // the second
                        for (int t = 0; t < ntags; ++t) {
                            const long long value = src.number<long long>("element tag list");
                            if (t == 0) physical = tag_value(src, value, "physical tag");
                            if (t == 1) entity = static_cast<std::int32_t>(tag_value(src, value, "elementary tag"));
                        }
                        const int per = gmsh_nodes(type);
                        if (per < 0) src.fail("unknown element type " + std::to_string(type));
                        const bool kept = gmsh_kept(type, physical);
                        std::array<std::uint64_t, 4> v{};
                        for (int k = 0; k < per; ++k) {
                            const auto node = src.number<std::uint64_t>("node");
                            if (kept && k < 4) v[k] = nodes.find(src, node, tag, false);
                        }
                        if (kept)
                            keep_element(mesh, type, v, tag, physical, entity);
                        else
                            mesh.other[gmsh_kind(type)] += 1;
                    }
                }
            }
            src.expect("$EndElements");
        } else {
            src.skip_past("$End" + section.substr(1));
        }
    }
    if (!have_nodes || !have_elements) src.fail("no $Nodes or no $Elements section");
    join_element_columns(columns, mesh);  // by the file's tags, before `element` renumbers them
    if (mesh.entity.from_elements())
        mesh.entities.resize(mesh.tets.size());
    else
        mesh.entities.clear();
    // A file export wrote names each element's input element: the leaves
    // of a refinement keep numbering the first input's elements.
    if (!element_of.empty())
        for (std::uint64_t& element : mesh.tet_tags)
            if (const auto it = element_of.find(element); it != element_of.end()) element = it->second;
}

// --- TetGen .node / .ele / .face ---------------------------------------------

/// STEM of STEM.ele or STEM.node.
std::string tetgen_stem(const std::string& input) {
    return input.substr(0, input.size() - detail::lowercase_extension(input).size());
}

/// The next line's words, '#' comments and blank lines skipped; empty at
/// the end of the file. `src.pos` is left at the line's start until the
/// next call, so a failure names that line.
std::vector<std::string> line_words(Source& src, std::size_t& next) {
    const std::string& d = src.data();
    while (next < d.size()) {
        src.pos = next;
        std::size_t end = d.find('\n', next);
        if (end == std::string::npos) end = d.size();
        next = end + 1;
        std::vector<std::string> words;
        std::size_t i = src.pos;
        while (i < end && d[i] != '#') {
            while (i < end && std::isspace(static_cast<unsigned char>(d[i])))
                ++i;
            const std::size_t start = i;
            while (i < end && d[i] != '#' && !std::isspace(static_cast<unsigned char>(d[i])))
                ++i;
            if (i > start) words.push_back(d.substr(start, i - start));
        }
        if (!words.empty()) return words;
    }
    return {};
}

/// A word of a TetGen line as T, or a failure naming `what`.
template <class T>
T word_value(Source& src, const std::string& w, const char* what) {
    T v{};
    const char* last = w.data() + w.size();
    auto [p, ec] = std::from_chars(w.data() + (w[0] == '+' ? 1 : 0), last, v);
    if (ec != std::errc() || p != last) src.fail(std::string("expected ") + what + ", found '" + w.substr(0, 40) + "'");
    return v;
}

/// A TetGen file's lines after its first: `count` of at least `words` words.
template <class Each>
void tetgen_records(Source& src, std::size_t& next, std::uint64_t count, std::size_t words, const char* what,
                    Each&& each) {
    if (count > src.data().size()) src.fail(std::string(what) + " count exceeds the file");
    for (std::uint64_t i = 0; i < count; ++i) {
        const std::vector<std::string> w = line_words(src, next);
        if (w.empty())
            src.fail("the file ends after " + std::to_string(i) + " of its " + std::to_string(count) + " " + what);
        if (w.size() < words)
            src.fail(std::string(what) + " " + w[0] + " has " + std::to_string(w.size()) + " numbers, not " +
                     std::to_string(words));
        each(i, w);
    }
}

/// TetGen's .node: points numbered from the first one's number on, with
/// their attributes (point data "attribute0", ...). Returns that number.
std::uint64_t read_tetgen_nodes(Source& src, RawMesh& mesh) {
    std::size_t next = 0;
    const std::vector<std::string> head = line_words(src, next);
    if (head.size() < 2) src.fail("expected '<points> 3 <attributes> <markers>'");
    const auto count = word_value<std::uint64_t>(src, head[0], "a point count");
    if (word_value<int>(src, head[1], "the dimension") != 3) src.fail("dimension " + head[1] + ": only 3-D points");
    const auto attributes = head.size() > 2 ? word_value<std::uint32_t>(src, head[2], "an attribute count") : 0u;
    if (attributes > 1024) src.fail(head[2] + " attributes a point (at most 1024)");
    std::vector<bool> kept(attributes);
    for (std::uint32_t a = 0; a < attributes; ++a)
        kept[a] = mesh.add_field("attribute" + std::to_string(a), 1);
    std::uint64_t first = 0;
    mesh.nodes.reserve(count);
    tetgen_records(src, next, count, 4 + attributes, "points", [&](std::uint64_t i, const std::vector<std::string>& w) {
        const auto number = word_value<std::uint64_t>(src, w[0], "a point number");
        if (i == 0) first = number;
        if (number != first + i)
            src.fail("point " + w[0] + " follows point " + std::to_string(first + i - 1) +
                     ": TetGen numbers its points consecutively");
        Vec3 x;
        for (int c = 0; c < 3; ++c) {
            x[c] = word_value<double>(src, w[1 + c], "a coordinate");
            if (!is_coordinate_in_range(x[c])) src.fail("point " + w[0] + out_of_range(x[c]));
        }
        mesh.nodes.push_back(x);
        if (!mesh.field_names.empty()) mesh.fields.emplace_back();
        std::size_t field = 0;
        for (std::uint32_t a = 0; a < attributes; ++a)
            if (kept[a]) mesh.fields.back()[field++] = word_value<double>(src, w[4 + a], "an attribute");
    });
    return first;
}

/// TetGen's .ele (tetrahedra of 4 or 10 nodes, corners first; the first
/// attribute, TetGen's region attribute, as the region) and .face (a
/// triangle with a boundary marker above 0 tags the faces it lies on).
void read_tetgen_cells(Source& src, RawMesh& mesh, std::uint64_t first, bool faces) {
    std::size_t next = 0;
    const std::vector<std::string> head = line_words(src, next);
    if (head.size() < (faces ? 1u : 2u))
        src.fail(faces ? "expected '<faces> <markers>'" : "expected '<tetrahedra> <nodes> <attributes>'");
    const auto count = word_value<std::uint64_t>(src, head[0], faces ? "a face count" : "a tetrahedron count");
    const int nodes = faces ? 3 : word_value<int>(src, head[1], "nodes a tetrahedron");
    if (!faces && nodes != 4 && nodes != 10) src.fail("tetrahedra of " + head[1] + " nodes (TetGen writes 4 or 10)");
    const bool marked = faces && head.size() > 1 && word_value<int>(src, head[1], "a marker count") > 0;
    const bool regions = !faces && head.size() > 2 && word_value<int>(src, head[2], "an attribute count") > 0;
    const std::size_t words = 1 + std::size_t(nodes) + (marked || regions ? 1 : 0);
    auto node = [&](const std::string& w, const std::string& cell) {
        const auto n = word_value<std::uint64_t>(src, w, "a point number");
        if (n < first || n - first >= mesh.nodes.size())
            src.fail(cell + " refers to point " + w + ", which is not defined");
        return n - first;
    };
    tetgen_records(
        src, next, count, words, faces ? "faces" : "tetrahedra", [&](std::uint64_t, const std::vector<std::string>& w) {
            const auto element = word_value<std::uint64_t>(src, w[0], "an element number");
            const std::string cell = (faces ? "face " : "tetrahedron ") + w[0];
            const std::string& tag_word = w[1 + std::size_t(nodes)];
            if (faces) {
                const long long marker = marked ? word_value<long long>(src, tag_word, "a marker") : 0;
                if (marker > 0)
                    mesh.add_triangle({node(w[1], cell), node(w[2], cell), node(w[3], cell)}, element,
                                      tag_value(src, marker, "boundary marker"));
                return;
            }
            std::uint32_t region = 0;
            if (regions) {
                const double a = word_value<double>(src, tag_word, "a region attribute");
                if (!(a == std::floor(a) && std::fabs(a) < 1e18))
                    src.fail(cell + " has region attribute " + tag_word + ", not a whole number");
                region = tag_value(src, static_cast<long long>(a), "region attribute");
            }
            mesh.add_tet({node(w[1], cell), node(w[2], cell), node(w[3], cell), node(w[4], cell)}, element, region);
        });
    if (!faces && nodes == 10 && count) mesh.high_order["TetGen 10-node tetrahedron"] += count;
}

/// A TetGen mesh: STEM.node and STEM.ele, and STEM.face where there is one.
void read_tetgen(const std::string& stem, RawMesh& mesh) {
    std::uint64_t first = 0;
    {
        Source nodes(stem + ".node");
        first = read_tetgen_nodes(nodes, mesh);
    }
    {
        Source tets(stem + ".ele");
        read_tetgen_cells(tets, mesh, first, false);
    }
    if (fs::exists(stem + ".face")) {
        Source faces(stem + ".face");
        read_tetgen_cells(faces, mesh, first, true);
    }
}

/// The N 1-based vertex indices of MEDIT element i (a `what`), 0-based.
template <std::size_t N>
std::array<std::uint64_t, N> medit_corners(Source& src, const RawMesh& mesh, const char* what, std::uint64_t i) {
    std::array<std::uint64_t, N> v;
    for (auto& x : v) {
        x = src.number<std::uint64_t>("vertex index");
        if (x < 1 || x > mesh.nodes.size())
            src.fail(std::string(what) + " " + std::to_string(i + 1) + " refers to vertex " + std::to_string(x) +
                     " of " + std::to_string(mesh.nodes.size()));
        --x;
    }
    return v;
}

void read_medit(Source& src, RawMesh& mesh) {
    // Records per keyword: integers after the coordinates (or only integers).
    static const std::map<std::string, int> skip_ints{
        {"Edges", 3},  {"Quadrilaterals", 5},   {"Hexahedra", 9},     {"Prisms", 7},           {"Corners", 1},
        {"Ridges", 1}, {"RequiredVertices", 1}, {"RequiredEdges", 1}, {"RequiredTriangles", 1}};
    bool have_vertices = false;
    // A file export wrote says that its vertex references are the levels
    // (kMeditLevelsComment); any other file's are labels, not levels.
    const bool levels = src.data().compare(0, std::strlen(kMeditLevelsComment), kMeditLevelsComment) == 0;
    while (true) {
        src.skip_space_and_comments();
        if (src.at_end()) break;
        const std::string keyword = src.word();
        if (keyword == "End") break;
        if (keyword == "MeshVersionFormatted") {
            const int v = src.number<int>("version");
            if (v < 1 || v > 4) src.fail("MeshVersionFormatted " + std::to_string(v) + " is not supported");
        } else if (keyword == "Dimension") {
            const int d = src.number<int>("dimension");
            if (d != 3) src.fail("dimension " + std::to_string(d) + ": only 3-D meshes hold tetrahedra");
        } else if (keyword == "Vertices") {
            have_vertices = true;
            const auto n = src.number<std::uint64_t>("vertex count");
            if (n > src.data().size()) src.fail("vertex count exceeds the file");
            mesh.nodes.reserve(n);
            for (std::uint64_t i = 0; i < n; ++i) {
                Vec3 x;
                for (auto& c : x)
                    c = src.number<double>("coordinate");
                const long long reference = src.number<long long>("vertex reference");
                for (double c : x)
                    if (!is_coordinate_in_range(c)) src.fail("vertex " + std::to_string(i + 1) + out_of_range(c));
                mesh.nodes.push_back(x);
                if (levels) mesh.levels.push_back(level_value(src, double(reference), i + 1, false));
            }
        } else if (keyword == "Tetrahedra" || keyword == "TetrahedraP2") {
            // P2: the four corners, then the six mid-edge vertices, dropped.
            if (!have_vertices) src.fail(keyword + " before Vertices");
            const int mid_edge = keyword == "TetrahedraP2" ? 6 : 0;
            const auto n = src.number<std::uint64_t>("tetrahedron count");
            if (n > src.data().size()) src.fail("tetrahedron count exceeds the file");
            for (std::uint64_t i = 0; i < n; ++i) {
                const auto v = medit_corners<4>(src, mesh, "tetrahedron", i);
                for (int k = 0; k < mid_edge; ++k)
                    src.number<std::uint64_t>("vertex index");
                mesh.add_tet(v, i + 1, tag_value(src, src.number<long long>("tetrahedron reference"), "reference"));
            }
            if (mid_edge && n) mesh.high_order[keyword] += n;
        } else if (keyword == "Triangles" || keyword == "TrianglesP2") {
            if (!have_vertices) src.fail(keyword + " before Vertices");
            const int mid_edge = keyword == "TrianglesP2" ? 3 : 0;
            const auto n = src.number<std::uint64_t>("triangle count");
            if (n > src.data().size()) src.fail("triangle count exceeds the file");
            for (std::uint64_t i = 0; i < n; ++i) {
                const auto v = medit_corners<3>(src, mesh, "triangle", i);
                for (int k = 0; k < mid_edge; ++k)
                    src.number<std::uint64_t>("vertex index");
                const std::uint32_t ref = tag_value(src, src.number<long long>("triangle reference"), "reference");
                if (ref)
                    mesh.add_triangle(v, i + 1, ref);
                else
                    mesh.other[keyword] += 1;
                if (ref && mid_edge) mesh.high_order[keyword] += 1;
            }
        } else if (auto it = skip_ints.find(keyword); it != skip_ints.end()) {
            const auto n = src.number<std::uint64_t>("count");
            for (std::uint64_t i = 0; i < n; ++i)
                for (int k = 0; k < it->second; ++k)
                    src.number<long long>("index");
            if (keyword != "Corners" && keyword.rfind("Required", 0) != 0 && keyword != "Ridges")
                mesh.other[keyword] += n;
        } else {
            src.fail("unknown MEDIT keyword '" + keyword.substr(0, 40) + "'");
        }
    }
    if (!have_vertices) src.fail("no Vertices section");
}

// --- VTK unstructured grids: .vtu and legacy .vtk ----------------------------

/// Integer arrays read as doubles: a fraction, a sign or a value past `most`
/// is an error, never truncated.
void require_whole(Source& src, const std::vector<double>& values, const std::string& name, double most) {
    for (std::size_t i = 0; i < values.size(); ++i)
        if (!(values[i] >= 0 && values[i] <= most && values[i] == std::floor(values[i])))
            src.fail(name + " value " + std::to_string(i) + " is not a whole number in 0.." +
                     std::to_string(static_cast<std::uint64_t>(most)));
}

/// A VTK unstructured grid as its arrays, whichever file it came from: the
/// points, each cell's end in the connectivity, the types; its point and
/// cell arrays by name and components, read when asked for.
struct VtkGrid {
    std::uint64_t points = 0, cells = 0;
    std::vector<double> xyz, ends, types, connectivity;
    std::vector<std::pair<std::string, int>> point_arrays, cell_arrays;
    std::function<std::vector<double>(const std::string&, std::uint64_t)> point_array, cell_array;
};

/// Point data: `level` gives the points' levels (what export writes), every
/// other array of 1 or 3 components a field.
void add_vtk_point_data(Source& src, const VtkGrid& g, RawMesh& mesh) {
    const std::uint64_t np = g.points;
    for (const auto& [name, components] : g.point_arrays) {
        if (name == "level" && components == 1) {
            const std::vector<double> level = g.point_array(name, np);
            mesh.levels.resize(np);
            for (std::uint64_t i = 0; i < np; ++i)
                mesh.levels[i] = level_value(src, level[i], i, false);
            continue;
        }
        const std::size_t first = mesh.field_names.size();
        if (components < 1 || components > 9) src.fail("point array '" + name + "' has a bad number of components");
        if (!mesh.add_field(name.empty() ? "field" : name, components)) continue;
        const std::vector<double> values = g.point_array(name, np * std::uint64_t(components));
        for (std::uint64_t i = 0; i < np; ++i)
            for (int c = 0; c < components; ++c) {
                const double v = values[i * std::uint64_t(components) + std::uint64_t(c)];
                if (!std::isfinite(v))
                    src.fail("point array '" + name + "': point " + std::to_string(i) + " has a non-finite value");
                mesh.fields[i][first + std::size_t(c)] = v;
            }
    }
}

/// A VTK cell array carried: its components and values, cell by cell.
struct CellArrayValues {
    std::size_t components = 1;
    std::vector<double> values;
};

/// The cell arrays import carries (detail::vtk_carried_cell_arrays), read
/// and checked finite, in mesh.cell_names' order; the rest named in
/// mesh.dropped_cell_data.
std::vector<CellArrayValues> read_vtk_cell_values(Source& src, const VtkGrid& g, RawMesh& mesh) {
    std::vector<CellArrayValues> arrays;
    for (const detail::CarriedCellArray& a :
         detail::vtk_carried_cell_arrays(g.cell_arrays, mesh.cell_names, mesh.dropped_cell_data)) {
        CellArrayValues& out = arrays.emplace_back();
        out.components = std::size_t(a.components);
        out.values = g.cell_array(a.name, g.cells * out.components);
        for (std::size_t i = 0; i < out.values.size(); ++i)
            if (!std::isfinite(out.values[i]))
                src.fail("cell array '" + a.name + "': cell " + std::to_string(i / out.components) +
                         " has a non-finite value");
    }
    return arrays;
}

/// The values of VTK cell c in `arrays` (mesh.cell_names, all of them),
/// as the cell values of the tetrahedron added last.
void add_cell_values(const std::vector<CellArrayValues>& arrays, std::uint64_t c, RawMesh& mesh) {
    for (const CellArrayValues& a : arrays)
        for (std::size_t i = 0; i < a.components; ++i)
            mesh.cell_values.push_back(a.values[c * a.components + i]);
}

/// Adds a VTK grid's points, point data, tetrahedra and tagged triangles:
/// regions (and boundaries, on triangles) from the first integer cell array
/// of a known name (tetstream's own export, meshio's, VTK's), element
/// numbers from `element` or the cell index.
void add_vtk_grid(Source& src, const VtkGrid& g, RawMesh& mesh) {
    const std::uint64_t np = g.points, nc = g.cells;
    if (np == 0 && !g.connectivity.empty()) src.fail("the cells refer to points, and there are none");
    require_whole(src, g.ends, "offsets", double(g.connectivity.size()));
    require_whole(src, g.types, "types", 255);
    require_whole(src, g.connectivity, "connectivity", double(np ? np - 1 : 0));
    for (std::uint64_t i = 0; i < np; ++i) {
        const Vec3 x{g.xyz[3 * i], g.xyz[3 * i + 1], g.xyz[3 * i + 2]};
        for (double c : x)
            if (!is_coordinate_in_range(c)) src.fail("point " + std::to_string(i) + out_of_range(c));
        mesh.nodes.push_back(x);
    }
    add_vtk_point_data(src, g, mesh);
    auto has = [&](const std::string& name) {
        return std::any_of(g.cell_arrays.begin(), g.cell_arrays.end(), [&](const auto& a) { return a.first == name; });
    };
    std::vector<std::string> cell_names;
    for (const auto& a : g.cell_arrays)
        cell_names.push_back(a.first);
    const std::vector<CellArrayValues> carried = read_vtk_cell_values(src, g, mesh);
    std::vector<double> regions, elements;
    if (const std::string name = detail::vtk_region_array(cell_names); !name.empty()) {
        regions = g.cell_array(name, nc);
        for (std::size_t i = 0; i < regions.size(); ++i)
            if (regions[i] != std::floor(regions[i]) || !(std::fabs(regions[i]) < 1e18))
                src.fail("cell array " + name + " value " + std::to_string(i) + " is not a whole number");
    }
    if (has("element")) {
        elements = g.cell_array("element", nc);
        require_whole(src, elements, "element", 9007199254740992.0);
    }
    auto region_of = [&](std::uint64_t c) {
        return regions.empty() ? 0 : tag_value(src, static_cast<long long>(regions[c]), "region");
    };
    std::uint64_t start = 0;
    for (std::uint64_t c = 0; c < nc; ++c) {
        const auto end = static_cast<std::uint64_t>(g.ends[c]);
        if (end < start) src.fail("cell " + std::to_string(c) + " has bad offsets");
        auto corners = [&](auto& v) {
            for (std::size_t k = 0; k < v.size(); ++k)
                v[k] = static_cast<std::uint64_t>(g.connectivity[start + k]);
        };
        const std::uint64_t element = elements.empty() ? c : static_cast<std::uint64_t>(elements[c]);
        const auto type = static_cast<std::uint8_t>(g.types[c]);
        const int kept = detail::vtk_corners(type, end - start);
        if (kept == 4) {
            std::array<std::uint64_t, 4> v;
            corners(v);
            mesh.add_tet(v, element, region_of(c));
            if (!carried.empty()) add_cell_values(carried, c, mesh);
            if (type != 10) mesh.high_order[detail::vtk_kind(type)] += 1;
        } else if (kept == 3 && region_of(c)) {
            std::array<std::uint64_t, 3> v;
            corners(v);
            mesh.add_triangle(v, element, region_of(c));
            if (type != 5) mesh.high_order[detail::vtk_kind(type)] += 1;
        } else {
            mesh.other[detail::vtk_kind(type)] += 1;
        }
        start = end;
    }
}

void read_vtu(Source& src, RawMesh& mesh) {
    const std::string& d = src.data();
    const std::size_t file = d.find("<VTKFile");
    if (file == std::string::npos) src.fail("not a VTK XML file");
    if (detail::xml_attribute_value(d, file, "type") != "UnstructuredGrid")
        src.fail("not an UnstructuredGrid .vtu file");
    // VTK's and meshio's default writers compress with zlib; VTK's LZ4 and
    // LZMA compressors are named and refused.
    const std::string compressor = detail::xml_attribute_value(d, file, "compressor");
    const bool compressed = !compressor.empty();
    if (compressed && compressor != "vtkZLibDataCompressor")
        src.fail("compressor " + compressor +
                 " is not supported (vtkZLibDataCompressor is: write the file with zlib "
                 "or uncompressed)");
    const bool header64 = detail::xml_attribute_value(d, file, "header_type") == "UInt64";
    if (detail::xml_attribute_value(d, file, "byte_order") == "BigEndian")
        src.fail("big-endian .vtu files are not supported");
    const std::size_t piece = d.find("<Piece");
    if (piece == std::string::npos) src.fail("no <Piece>");
    if (d.find("<Piece", piece + 1) != std::string::npos) src.fail("more than one <Piece> is not supported");
    auto count_attribute = [&](std::size_t tag, const char* name) {
        const std::string v = detail::xml_attribute_value(d, tag, name);
        std::uint64_t n = 0;
        auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
        src.pos = tag;
        if (v.empty() || ec != std::errc() || p != v.data() + v.size())
            src.fail(std::string("attribute ") + name + " is missing or not a number");
        return n;
    };
    const std::uint64_t np = count_attribute(piece, "NumberOfPoints");
    const std::uint64_t nc = count_attribute(piece, "NumberOfCells");
    if (np > d.size() || nc > d.size()) src.fail("point or cell count exceeds the file");
    const std::size_t appended = d.find("<AppendedData");
    std::size_t base = std::string::npos;
    bool appended_base64 = false;
    if (appended != std::string::npos) {
        const std::string encoding = detail::xml_attribute_value(d, appended, "encoding");
        if (encoding != "raw" && encoding != "base64")
            src.fail("appended data encoding '" + encoding + "' is not supported (raw and base64 are)");
        appended_base64 = encoding == "base64";
        const std::size_t underscore = d.find('_', d.find('>', appended));
        if (underscore == std::string::npos) src.fail("<AppendedData> has no '_' before its data");
        base = underscore + 1;
    }
    // The bytes of the binary DataArray at `at`: inline base64
    // (format="binary") or appended (raw or base64), zlib-compressed or not.
    // A file cut inside its appended data has no closing tag: its end is the file's.
    const std::size_t appended_end =
        appended == std::string::npos ? d.size() : std::min(d.find("</AppendedData", appended), d.size());
    if (base != std::string::npos && base > appended_end) src.fail("<AppendedData> has no data");
    auto binary_array_bytes = [&](std::size_t at, std::uint64_t want) -> std::string {
        const std::string format = detail::xml_attribute_value(d, at, "format");
        if (format == "binary") {
            const std::size_t open = d.find('>', at) + 1;
            const std::size_t close = d.find("</DataArray", open);
            if (close == std::string::npos) src.fail("a DataArray has no end");
            return detail::vtk_base64_array_bytes(std::string_view(d).substr(open, close - open), header64, compressed,
                                                  want);
        }
        if (format != "appended" || base == std::string::npos)
            src.fail("DataArray format " + format + " is not supported");
        const std::uint64_t offset = count_attribute(at, "offset");
        if (offset > appended_end - base) src.fail("a DataArray's offset lies beyond the appended data");
        src.pos = base + offset;
        const std::string_view data = std::string_view(d).substr(src.pos, appended_end - src.pos);
        return appended_base64 ? detail::vtk_base64_array_bytes(data, header64, compressed, want)
                               : detail::vtk_array_bytes(data, header64, compressed, want);
    };
    // Reads the DataArray inside `section` (or named `name`) as doubles.
    auto read_array = [&](std::size_t from, const std::string& name, std::uint64_t count) {
        std::size_t at = from;
        while (true) {
            at = d.find("<DataArray", at);
            if (at == std::string::npos || (appended != std::string::npos && at > appended))
                src.fail("no DataArray " + name);
            if (name.empty() || detail::xml_attribute_value(d, at, "Name") == name) break;
            ++at;
        }
        const std::string type = detail::xml_attribute_value(d, at, "type");
        const std::string format = detail::xml_attribute_value(d, at, "format");
        std::vector<double> out;
        out.reserve(std::min<std::uint64_t>(count, d.size()));  // a count the file cannot hold fails below
        if (format == "ascii") {
            src.pos = d.find('>', at) + 1;
            for (std::uint64_t i = 0; i < count; ++i)
                out.push_back(src.number<double>(("value of " + name).c_str()));
            return out;
        }
        const detail::VtkType value = detail::vtk_type(type);
        if (!value.bytes) src.fail("DataArray " + name + ": type " + type + " is not supported");
        const std::uint64_t want = count * std::uint64_t(value.bytes);
        std::string bytes;
        try {
            bytes = binary_array_bytes(at, want);
        } catch (const detail::VtkBinaryError& e) {
            src.fail("DataArray " + name + ": " + e.what);
        }
        if (bytes.size() != want) src.fail("DataArray " + name + " has the wrong size", format == "appended");
        for (std::uint64_t i = 0; i < count; ++i)
            out.push_back(value.value(bytes.data() + i * std::uint64_t(value.bytes)));
        return out;
    };
    const std::size_t points = d.find("<Points", piece);
    const std::size_t cells = d.find("<Cells", piece);
    if (points == std::string::npos || cells == std::string::npos) src.fail("no <Points> or no <Cells>");
    VtkGrid g;
    g.points = np;
    g.cells = nc;
    g.xyz = read_array(points, "", 3 * np);
    g.ends = read_array(cells, "offsets", nc);
    g.types = read_array(cells, "types", nc);
    require_whole(src, g.ends, "offsets", double(d.size()));
    const std::uint64_t conn_count = nc ? static_cast<std::uint64_t>(g.ends.back()) : 0;
    if (conn_count > d.size())
        src.fail("the last offset, " + std::to_string(conn_count) + ", asks for more connectivity than the file holds");
    g.connectivity = read_array(cells, "connectivity", conn_count);
    // The arrays of <PointData> and <CellData>, read when asked for.
    // A cell array of a type import cannot read (String) is listed with 0
    // components: not carried, and named as such.
    auto arrays_of = [&](const char* section, const char* close, std::size_t& at) {
        std::vector<std::pair<std::string, int>> arrays;
        at = d.find(section, piece);
        if (at == std::string::npos) return arrays;
        const std::size_t open_end = d.find('>', at);
        const std::size_t end = d[open_end - 1] == '/' ? open_end : d.find(close, at);
        const bool cell = std::string_view(section) == "<CellData";
        for (std::size_t a = d.find("<DataArray", at); a < end; a = d.find("<DataArray", a + 1)) {
            const std::string components = detail::xml_attribute_value(d, a, "NumberOfComponents");
            const bool readable = detail::xml_attribute_value(d, a, "format") == "ascii" ||
                                  detail::vtk_type(detail::xml_attribute_value(d, a, "type")).bytes > 0;
            arrays.emplace_back(detail::xml_attribute_value(d, a, "Name"), cell && !readable ? 0
                                                                           : components.empty()
                                                                               ? 1
                                                                               : std::atoi(components.c_str()));
        }
        return arrays;
    };
    std::size_t point_data = 0, cell_data = 0;
    g.point_arrays = arrays_of("<PointData", "</PointData>", point_data);
    g.cell_arrays = arrays_of("<CellData", "</CellData>", cell_data);
    g.point_array = [&](const std::string& name, std::uint64_t count) { return read_array(point_data, name, count); };
    g.cell_array = [&](const std::string& name, std::uint64_t count) { return read_array(cell_data, name, count); };
    add_vtk_grid(src, g, mesh);
}

/// Legacy VTK's array values (ASCII, or big-endian binary after the header
/// line), as doubles: `count` values of `type`.
std::vector<double> legacy_values(Source& src, bool binary, const std::string& type, std::uint64_t count,
                                  const std::string& what) {
    // Each legacy type as the XML type vtk_type decodes, and its size.
    static const std::map<std::string, std::pair<std::string, std::size_t>> kinds{{"unsigned_char", {"UInt8", 1}},
                                                                                  {"char", {"Int8", 1}},
                                                                                  {"unsigned_short", {"UInt16", 2}},
                                                                                  {"short", {"Int16", 2}},
                                                                                  {"unsigned_int", {"UInt32", 4}},
                                                                                  {"int", {"Int32", 4}},
                                                                                  {"float", {"Float32", 4}},
                                                                                  {"unsigned_long", {"UInt64", 8}},
                                                                                  {"long", {"Int64", 8}},
                                                                                  {"double", {"Float64", 8}},
                                                                                  {"vtktypeint64", {"Int64", 8}},
                                                                                  {"vtkIdType", {"Int64", 8}},
                                                                                  {"vtktypeuint64", {"UInt64", 8}},
                                                                                  {"vtktypeint32", {"Int32", 4}},
                                                                                  {"vtktypeuint32", {"UInt32", 4}}};
    const auto it = kinds.find(type);
    if (it == kinds.end()) src.fail(what + ": data type '" + type.substr(0, 40) + "' is not supported");
    const auto& [xml_type, bytes] = it->second;
    if (!binary) {  // grown as read: a count the file cannot hold fails at its end, not in an allocation
        if (count > src.data().size()) src.fail(what + ": " + std::to_string(count) + " values exceed the file");
        std::vector<double> out;
        out.reserve(std::min<std::uint64_t>(count, src.data().size() / 2));
        for (std::uint64_t i = 0; i < count; ++i)
            out.push_back(src.number<double>(what.c_str()));
        return out;
    }
    src.end_line();
    if ((src.data().size() - std::min(src.pos, src.data().size())) / bytes < count)
        src.fail(what + ": the file ends inside its " + std::to_string(count) + " values", true);
    std::vector<double> out(count);
    const char* p = src.data().data() + src.pos;
    char value[8];
    const detail::VtkType decode = detail::vtk_type(xml_type);
    for (std::uint64_t i = 0; i < count; ++i, p += bytes) {
        std::reverse_copy(p, p + bytes, value);  // big-endian in the file
        out[i] = decode.value(value);
    }
    src.pos += count * bytes;
    return out;
}

/// A legacy array name: VTK writes a space as %20 (any byte as %XX).
std::string legacy_name(const std::string& word) {
    std::string name;
    for (std::size_t i = 0; i < word.size(); ++i) {
        if (word[i] == '%' && i + 2 < word.size() && std::isxdigit(static_cast<unsigned char>(word[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(word[i + 2]))) {
            name += static_cast<char>(std::stoi(word.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            name += word[i];
        }
    }
    return name;
}

/// A legacy VTK file (`# vtk DataFile Version 2.0` to 5.1, ASCII or
/// BINARY) holding an UNSTRUCTURED_GRID: its points, cells (the old
/// CELLS n size layout and 5.1's OFFSETS and CONNECTIVITY), cell types, and
/// the SCALARS, VECTORS and FIELD arrays of its POINT_DATA and CELL_DATA.
void read_legacy_vtk(Source& src, RawMesh& mesh) {
    const std::string& d = src.data();
    if (d.compare(0, 22, "# vtk DataFile Version") != 0) src.fail("not a legacy VTK file ('# vtk DataFile Version')");
    src.pos = 22;
    const double version = src.number<double>("a version");
    src.end_line();
    src.end_line();  // the title
    const std::string encoding = src.word();
    if (encoding != "ASCII" && encoding != "BINARY")
        src.fail("expected ASCII or BINARY, found '" + encoding.substr(0, 40) + "'");
    const bool binary = encoding == "BINARY";
    src.expect("DATASET");
    const std::string dataset = src.word();
    if (dataset != "UNSTRUCTURED_GRID")
        src.fail("DATASET " + dataset.substr(0, 40) + ": only UNSTRUCTURED_GRID holds tetrahedra");
    VtkGrid g;
    std::map<std::string, std::vector<double>> point_values, cell_values;
    std::map<std::string, std::vector<double>>* values = nullptr;  // the current POINT_DATA or CELL_DATA
    std::vector<std::pair<std::string, int>>* names = nullptr;
    std::uint64_t tuples = 0;
    auto count = [&](const char* what) {
        const auto n = src.number<std::uint64_t>(what);
        if (n > d.size()) src.fail(std::string(what) + " exceeds the file");
        return n;
    };
    auto keep = [&](const std::string& name, int components, std::vector<double> v) {
        if (!values) src.fail("array '" + name + "' outside POINT_DATA and CELL_DATA");
        if (values->count(name)) return;  // VTK reads the first of a name
        names->emplace_back(name, components);
        (*values)[name] = std::move(v);
    };
    auto skip_metadata = [&] {  // VTK 9's array information: up to a blank line
        const std::size_t blank = d.find("\n\n", src.pos);
        src.pos = blank == std::string::npos ? d.size() : blank + 2;
    };
    while (!src.at_end()) {
        const std::string keyword = src.word();
        if (keyword == "POINTS") {
            g.points = count("a point count");
            g.xyz = legacy_values(src, binary, src.word(), 3 * g.points, "POINTS");
        } else if (keyword == "CELLS") {
            const std::uint64_t a = count("a cell count"), b = count("a size");
            if (version >= 5) {  // OFFSETS a values, CONNECTIVITY b values
                src.expect("OFFSETS");
                std::vector<double> offsets = legacy_values(src, binary, src.word(), a, "OFFSETS");
                if (!offsets.empty() && offsets[0] != 0) src.fail("OFFSETS: the first offset is not 0");
                src.expect("CONNECTIVITY");
                g.connectivity = legacy_values(src, binary, src.word(), b, "CONNECTIVITY");
                g.cells = a ? a - 1 : 0;
                g.ends.assign(offsets.begin() + (a ? 1 : 0), offsets.end());
            } else {  // a cells, b values: each cell's point count, then its points
                const std::vector<double> all = legacy_values(src, binary, "int", b, "CELLS");
                g.cells = a;
                for (std::uint64_t i = 0, c = 0; c < a; ++c) {
                    if (i >= all.size() || !(all[i] >= 0 && all[i] <= double(all.size() - i - 1)))
                        src.fail("CELLS: cell " + std::to_string(c) + " has a bad point count");
                    const auto n = static_cast<std::uint64_t>(all[i]);
                    g.connectivity.insert(g.connectivity.end(), all.begin() + std::ptrdiff_t(i + 1),
                                          all.begin() + std::ptrdiff_t(i + 1 + n));
                    g.ends.push_back(double(g.connectivity.size()));
                    i += 1 + n;
                }
            }
        } else if (keyword == "CELL_TYPES") {
            g.types = legacy_values(src, binary, "int", count("a cell type count"), "CELL_TYPES");
        } else if (keyword == "POINT_DATA" || keyword == "CELL_DATA") {
            tuples = count("a count");
            values = keyword == "POINT_DATA" ? &point_values : &cell_values;
            names = keyword == "POINT_DATA" ? &g.point_arrays : &g.cell_arrays;
        } else if (keyword == "SCALARS") {
            const std::string name = legacy_name(src.word()), type = src.word();
            int components = 1;
            const std::size_t line_end = d.find('\n', src.pos);
            src.skip_space();
            if (src.pos < line_end && std::isdigit(static_cast<unsigned char>(d[src.pos])))
                components = src.number<int>("a component count");
            if (components < 1 || components > 9) src.fail("SCALARS " + name + ": bad component count");
            src.expect("LOOKUP_TABLE");
            src.word();
            keep(name, components, legacy_values(src, binary, type, tuples * std::uint64_t(components), name));
        } else if (keyword == "VECTORS" || keyword == "NORMALS") {
            const std::string name = legacy_name(src.word()), type = src.word();
            keep(name, 3, legacy_values(src, binary, type, 3 * tuples, name));
        } else if (keyword == "FIELD") {
            src.word();  // the field's name
            const std::uint64_t arrays = count("an array count");
            for (std::uint64_t k = 0; k < arrays; ++k) {
                std::string word = src.word();
                while (word == "METADATA") {  // VTK 9 writes one after each array of a FIELD
                    skip_metadata();
                    word = src.word();
                }
                const std::string name = legacy_name(word);
                const auto components = src.number<int>("a component count");
                const std::uint64_t n = count("a tuple count");
                const std::string type = src.word();
                if (components < 1) src.fail("FIELD array " + name + ": bad component count");
                std::vector<double> v = legacy_values(src, binary, type, n * std::uint64_t(components), name);
                if (values && n == tuples) keep(name, components, std::move(v));  // else field data: not a grid's
            }
        } else if (keyword == "METADATA") {
            skip_metadata();
        } else if (keyword == "LOOKUP_TABLE") {
            src.word();
            const std::uint64_t n = count("a table size");
            if (binary) {
                src.end_line();
                src.pos += std::min<std::uint64_t>(4 * n, d.size() - src.pos);
            } else {
                legacy_values(src, false, "float", 4 * n, "LOOKUP_TABLE");
            }
        } else {
            src.fail("legacy VTK keyword '" + keyword.substr(0, 40) + "' is not supported");
        }
    }
    if (g.xyz.empty() && g.points) src.fail("no POINTS");
    if (g.types.size() != g.cells)
        src.fail("CELL_TYPES gives " + std::to_string(g.types.size()) + " types for " + std::to_string(g.cells) +
                 " cells");
    // Each array is asked for once: handed over, not copied.
    g.point_array = [&](const std::string& name, std::uint64_t n) {
        std::vector<double>& v = point_values.at(name);
        if (v.size() != n) src.fail("point array '" + name + "' has the wrong size");
        return std::move(v);
    };
    g.cell_array = [&](const std::string& name, std::uint64_t n) {
        std::vector<double>& v = cell_values.at(name);
        if (v.size() != n) src.fail("cell array '" + name + "' has the wrong size");
        return std::move(v);
    };
    add_vtk_grid(src, g, mesh);
}

/// What tag_tetrahedra gives each tetrahedron: OriginTags but the cell
/// values, which stay in RawMesh::cell_values (the mesh is in memory once).
struct TetTags {
    std::uint64_t element = 0;
    std::uint32_t region = 0;
    std::array<std::uint32_t, 4> faces{};
    std::uint8_t twins = 0;
};

/// The origin tags of every tetrahedron: its element and region, and each
/// face's boundary tag from the tagged triangles that lie on it. A
/// triangle on two tetrahedra's faces is an interior surface (both faces
/// get the tag and a twin bit, so that an export writes it once); one on no
/// face is counted and dropped; one on more than two faces, or a face two
/// triangles tag, cannot happen in a conforming mesh and is refused.
std::vector<TetTags> tag_tetrahedra(const Source& src, const RawMesh& mesh, ImportReport& report) {
    std::vector<TetTags> tags(mesh.tets.size());
    for (std::size_t t = 0; t < tags.size(); ++t) {
        tags[t].element = mesh.tet_tags[t];
        tags[t].region = mesh.tet_regions[t];
    }
    using Face = std::array<std::uint64_t, 3>;
    auto sorted = [](Face f) {
        std::sort(f.begin(), f.end());
        return f;
    };
    struct FaceHash {
        std::size_t operator()(const Face& f) const {
            return std::hash<std::uint64_t>()(f[0] * 0x9E3779B97F4A7C15ull ^ f[1] * 0xC2B2AE3D27D4EB4Full ^ f[2]);
        }
    };
    std::unordered_map<Face, std::uint64_t, FaceHash> triangle_of;  // sorted nodes: triangle index
    triangle_of.reserve(mesh.triangles.size());
    for (std::uint64_t i = 0; i < mesh.triangles.size(); ++i)
        if (!triangle_of.try_emplace(sorted(mesh.triangles[i]), i).second) ++report.duplicate_triangles;
    if (triangle_of.empty()) return tags;
    std::vector<std::uint8_t> hits(mesh.triangles.size(), 0);
    std::vector<std::pair<std::size_t, int>> faces;  // (tetrahedron, face) per tagged face
    for (std::size_t t = 0; t < mesh.tets.size(); ++t)
        for (int f = 0; f < 4; ++f) {
            const auto& c = kTetFaceCorners[f];
            const auto it = triangle_of.find(sorted({mesh.tets[t][c[0]], mesh.tets[t][c[1]], mesh.tets[t][c[2]]}));
            if (it == triangle_of.end()) continue;
            if (++hits[it->second] > 2)
                throw FormatError(src.path() + ": triangle (element " +
                                  std::to_string(mesh.triangle_elements[it->second]) +
                                  ") is a face of more than two tetrahedra: the mesh does not conform");
            tags[t].faces[f] = mesh.triangle_tags[it->second];
            faces.emplace_back(t, f);
        }
    for (const auto& [t, f] : faces) {
        const auto& c = kTetFaceCorners[f];
        const std::uint64_t i = triangle_of.at(sorted({mesh.tets[t][c[0]], mesh.tets[t][c[1]], mesh.tets[t][c[2]]}));
        if (hits[i] == 2) tags[t].twins = static_cast<std::uint8_t>(tags[t].twins | 1u << f);
    }
    for (const auto& [face, i] : triangle_of) {
        if (hits[i] == 0)
            ++report.unmatched_triangles;
        else
            ++report.boundary_triangles;
    }
    return tags;
}

/// Every tag the mesh uses and every name it gives.
std::vector<TagName> tag_list(const RawMesh& mesh, const std::vector<TetTags>& tags) {
    std::set<std::uint32_t> regions, boundaries;
    for (const TetTags& t : tags) {
        if (t.region) regions.insert(t.region);
        for (const std::uint32_t f : t.faces)
            if (f) boundaries.insert(f);
    }
    return detail::tag_list(mesh.names, regions, boundaries);
}

}  // namespace

namespace detail {

void read_gmsh_entities(const std::string& path, std::string data, std::uint64_t base, bool binary,
                        EntityPhysicals& physicals) {
    Source src(path, std::move(data), base);
    read_entities(src, binary, physicals);
}

void read_gmsh_physical_names(const std::string& path, std::string data, std::uint64_t base, TagNames& names) {
    Source src(path, std::move(data), base);
    read_physical_names(src, names);
}

GmshDataHeader read_gmsh_data_header(const std::string& path, std::string data, std::uint64_t base,
                                     const std::string& kind, std::uint64_t most) {
    Source src(path, std::move(data), base);
    return read_data_header(src, kind, most);
}

namespace {
/// claim_field's rule, for at most `most` values.
bool claim_values(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                  int components, std::size_t most) {
    const std::size_t bytes = name.size() + (components == 3 ? 2 : 0);
    const bool taken = std::find(names.begin(), names.end(), components == 3 ? name + ".x" : name) != names.end();
    if (names.size() + std::size_t(components) > most || (components != 1 && components != 3) ||
        bytes > std::size_t(kMaxAttributeNameBytes) || name.empty() || taken) {
        dropped.push_back(name);
        return false;
    }
    for (int c = 0; c < components; ++c)
        names.push_back(components == 1 ? name : name + "." + "xyz"[c]);
    return true;
}
}  // namespace

bool claim_field(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                 int components) {
    return claim_values(names, dropped, name, components, kMaxVertexAttributes);
}

bool claim_cell_values(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                       int components) {
    if (name == "region" || name == "element") {  // the cell arrays export writes beside them
        dropped.push_back(name);
        return false;
    }
    return claim_values(names, dropped, name, components, kMaxCellValues);
}

bool holds_array(const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end() ||
           std::find(names.begin(), names.end(), name + ".x") != names.end();
}

bool claim_element_data(std::vector<std::string>& names, std::vector<std::string>& dropped, const std::string& name,
                        int components) {
    const bool seen = holds_array(names, name) || std::find(dropped.begin(), dropped.end(), name) != dropped.end();
    return name != "element" && !seen && claim_cell_values(names, dropped, name, components);
}

bool GmshEntitySlot::claim(std::vector<std::string>& names, std::vector<std::string>& dropped) {
    if (!tried) {
        tried = true;
        const auto first = static_cast<std::ptrdiff_t>(names.size());
        if (claim_cell_values(names, dropped, kGmshEntityCellValue, 1)) index = first;
    }
    return from_elements();
}

std::ptrdiff_t GmshEntitySlot::claim_section(std::vector<std::string>& names, std::vector<std::string>& dropped,
                                             const std::string& name, int components) {
    const auto first = static_cast<std::ptrdiff_t>(names.size());
    if (name == kGmshEntityCellValue && components == 1 && !from_data && (index >= 0 || !tried)) {
        if (index < 0) {
            tried = true;
            if (!claim_cell_values(names, dropped, name, 1)) return -1;
            index = first;
        }
        from_data = true;
        return index;
    }
    return claim_element_data(names, dropped, name, components) ? first : -1;
}

std::vector<CarriedCellArray> vtk_carried_cell_arrays(const std::vector<std::pair<std::string, int>>& arrays,
                                                      std::vector<std::string>& names,
                                                      std::vector<std::string>& dropped) {
    std::vector<std::string> all;
    for (const auto& a : arrays)
        all.push_back(a.first);
    const std::string region = vtk_region_array(all);
    std::vector<CarriedCellArray> carried;
    for (std::size_t i = 0; i < arrays.size(); ++i) {
        const auto& [name, components] = arrays[i];
        if (name == region || name == "element") continue;
        if (std::find(all.begin(), all.begin() + std::ptrdiff_t(i), name) != all.begin() + std::ptrdiff_t(i))
            continue;  // VTK reads the first of a name
        const std::size_t first = names.size();
        if (claim_cell_values(names, dropped, name, components)) carried.push_back({name, components, first});
    }
    return carried;
}

std::string level_problem(double v, std::uint64_t node) {
    if (v >= 0 && v <= kLevelCeiling && v == std::floor(v)) return {};
    return "node " + std::to_string(node) + " has level " + std::to_string(v) + " (a whole number in 0.." +
           std::to_string(kLevelCeiling) + ")";
}

void report_read(const ImportOptions& o, std::uint64_t nodes, std::uint64_t tets,
                 const std::map<std::string, std::uint64_t>& other,
                 const std::map<std::string, std::uint64_t>& high_order, double seconds, ImportReport& report) {
    char text[160];
    std::snprintf(text, sizeof text, "read %llu nodes and %llu tetrahedra in %.1f s",
                  static_cast<unsigned long long>(nodes), static_cast<unsigned long long>(tets), seconds);
    ProgressThrottle(o.progress, "import", 0).note(text, seconds);
    report.nodes = nodes;
    report.tetrahedra = tets;
    for (const auto& [kind, count] : other) {
        report.other_cells += count;
        report.other_cell_kinds.push_back(kind + ": " + std::to_string(count));
    }
    for (const auto& [kind, count] : high_order) {
        report.high_order_cells += count;
        report.high_order_kinds.push_back(kind + ": " + std::to_string(count));
    }
    if (tets == 0) {
        // Name what was there: a mesh of hexahedra, say, is refused by
        // name, not as an empty file.
        std::string kinds;
        for (const std::string& k : report.other_cell_kinds)
            kinds += (kinds.empty() ? ": " : ", ") + k;
        throw FormatError(o.input + ": no tetrahedra (" + std::to_string(report.other_cells) + " other cells" + kinds +
                          ")");
    }
}

bool check_input_tet(const std::string& path, std::uint64_t element, const std::array<const Vec3*, 4>& p) {
    // The sign from the scale-free relative volume: orient3d's own
    // rounding is relative to the mesh's units.
    const double relative = relative_volume(*p[0], *p[1], *p[2], *p[3]);
    char text[200];
    if (!(std::fabs(relative) > kDegenerateRelativeVolume)) {
        std::snprintf(text, sizeof text,
                      "relative volume %.3g, the floor is %.0e: its four nodes are all but "
                      "coplanar",
                      relative, kDegenerateRelativeVolume);
        throw FormatError(path + ": tetrahedron (element " + std::to_string(element) + ") is degenerate: " + text);
    }
    if (const double six = std::fabs(orient3d(*p[0], *p[1], *p[2], *p[3])); !(six >= kSmallestInputSixVolume)) {
        std::snprintf(text, sizeof text,
                      "volume %.3g, below the %.0e whose leaves keep normal doubles "
                      "(rescale the mesh)",
                      six / 6.0, kSmallestInputSixVolume / 6.0);
        if (six == 0.0)
            std::snprintf(text, sizeof text, "a volume too small for a double (below %.0e: rescale the mesh)",
                          kSmallestInputSixVolume / 6.0);
        throw FormatError(path + ": tetrahedron (element " + std::to_string(element) + ") has " + text);
    }
    return relative < 0.0;
}

std::uint64_t centroid_key(const std::array<const Vec3*, 4>& p, const Vec3& lo, const Vec3& hi) {
    std::array<std::uint32_t, 3> q{};
    for (int a = 0; a < 3; ++a) {
        double c = 0;
        for (int k = 0; k < 4; ++k)
            c += (*p[k])[a];
        const double span = hi[a] - lo[a];
        const double u = span > 0 ? (0.25 * c - lo[a]) / span : 0.0;
        q[a] = static_cast<std::uint32_t>(std::clamp(u, 0.0, 1.0) * double((1u << 21) - 1));
    }
    return hilbert_index(q);
}

std::vector<TagName> tag_list(const TagNames& names, const std::set<std::uint32_t>& regions,
                              const std::set<std::uint32_t>& boundaries) {
    TagNames all = names;
    for (const std::uint32_t r : regions)
        all.try_emplace({3u, r});
    for (const std::uint32_t b : boundaries)
        all.try_emplace({2u, b});
    std::vector<TagName> list;
    for (const auto& [key, name] : all)
        list.push_back({key.first, key.second, name});
    return list;
}

}  // namespace detail

std::vector<std::string> import_input_files(const std::string& input) {
    const std::string ext = detail::lowercase_extension(input);
    if (ext != ".ele" && ext != ".node") return {input};
    const std::string stem = tetgen_stem(input);
    std::vector<std::string> files{stem + ".node", stem + ".ele"};
    if (fs::exists(stem + ".face")) files.push_back(stem + ".face");
    return files;
}

ImportReport import_mesh(const ImportOptions& o) {
    if (o.chunk_tets == 0 || o.chunk_tets > kMaxChunkTets)
        throw SettingError("tetrahedra a chunk must be between 1 and " + std::to_string(kMaxChunkTets));
    if (o.memory_bytes) return detail::import_mesh_bounded(o);
    const std::string ext = detail::lowercase_extension(o.input);
    const bool tetgen = ext == ".ele" || ext == ".node";
    if (ext != ".msh" && ext != ".mesh" && ext != ".vtu" && ext != ".vtk" && !tetgen)
        throw SettingError(o.input + ": unknown input format '" + ext +
                           "' (expected .msh, .mesh, .vtu, .vtk, or TetGen's .ele or .node)");
    const auto start = std::chrono::steady_clock::now();
    RawMesh mesh;
    if (tetgen) {
        read_tetgen(tetgen_stem(o.input), mesh);
    } else {
        Source src(o.input);
        if (ext == ".msh") read_msh(src, mesh);
        if (ext == ".mesh") read_medit(src, mesh);
        if (ext == ".vtu") read_vtu(src, mesh);
        if (ext == ".vtk") read_legacy_vtk(src, mesh);
    }
    ImportReport report;
    detail::report_read(o, mesh.nodes.size(), mesh.tets.size(), mesh.other, mesh.high_order,
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), report);

    // Orientation: flip negative tetrahedra, refuse degenerate ones.
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        auto& v = mesh.tets[t];
        if (detail::check_input_tet(o.input, mesh.tet_tags[t],
                                    {&mesh.nodes[v[0]], &mesh.nodes[v[1]], &mesh.nodes[v[2]], &mesh.nodes[v[3]]})) {
            std::swap(v[2], v[3]);
            ++report.reoriented;
        }
    }
    // Global vertex ids: used nodes in file order.
    std::vector<std::uint64_t> id(mesh.nodes.size(), ~std::uint64_t(0));
    for (const auto& v : mesh.tets)
        for (std::uint64_t n : v)
            id[n] = 0;
    std::uint64_t used = 0;
    for (auto& i : id)
        if (i == 0) i = used++;
    report.vertices = used;

    // Hilbert order of the centroids over the bounding box.
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (const Vec3& x : mesh.nodes)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], x[a]);
            hi[a] = std::max(hi[a], x[a]);
        }
    std::vector<std::pair<std::uint64_t, std::uint64_t>> order(mesh.tets.size());
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        const auto& v = mesh.tets[t];
        order[t] = {
            detail::centroid_key({&mesh.nodes[v[0]], &mesh.nodes[v[1]], &mesh.nodes[v[2]], &mesh.nodes[v[3]]}, lo, hi),
            t};
    }
    std::sort(order.begin(), order.end());

    const std::vector<TetTags> tags = tag_tetrahedra(Source::named(o.input), mesh, report);
    const std::vector<TagName> names = tag_list(mesh, tags);
    for (const TagName& n : names)
        (n.dimension == 3 ? report.regions : report.boundaries) += 1;
    TetsHeader header;
    header.generator = o.generator;
    header.tagged = true;
    header.tag_names = names;
    header.cell_names = mesh.cell_names;
    header.attribute_count = static_cast<std::uint32_t>(mesh.field_names.size());
    for (std::size_t a = 0; a < mesh.field_names.size(); ++a)
        header.attribute_names[a] = mesh.field_names[a];
    report.fields = mesh.field_names;
    report.dropped_fields = mesh.dropped_fields;
    report.dropped_cell_data = mesh.dropped_cell_data;
    report.cell_values = mesh.cell_names;
    report.levels = !mesh.levels.empty();
    MeshChunkWriter out(o.output, header, (order.size() + o.chunk_tets - 1) / o.chunk_tets, o.progress, "import");
    auto input_vertex = [&](std::uint64_t n) {
        Vertex v = make_input_vertex(mesh.nodes[n], id[n], mesh.levels.empty() ? 0 : mesh.levels[n]);
        if (!mesh.fields.empty()) v.attributes = mesh.fields[n];
        return v;
    };
    for (std::uint64_t first = 0; first < order.size(); first += o.chunk_tets) {
        out.begin_chunk();
        const std::uint64_t end = std::min<std::uint64_t>(order.size(), first + o.chunk_tets);
        for (std::uint64_t i = first; i < end; ++i) {
            const auto& v = mesh.tets[order[i].second];
            std::array<std::uint32_t, 4> local{};
            for (int c = 0; c < 4; ++c)
                local[c] = out.intern(v[c], [&] { return input_vertex(v[c]); });
            const std::size_t t = order[i].second;
            OriginTags origin;
            origin.element = tags[t].element;
            origin.region = tags[t].region;
            origin.faces = tags[t].faces;
            origin.twins = tags[t].twins;
            if (!mesh.cell_values.empty()) {
                const std::size_t n = mesh.cell_names.size();
                std::copy_n(mesh.cell_values.begin() + std::ptrdiff_t(t * n), n, origin.cells.begin());
            }
            if (!mesh.entities.empty()) origin.cells[std::size_t(mesh.entity.index)] = mesh.entities[t];
            out.add_tet(local, origin);
        }
        out.end_chunk();
    }
    report.summary = out.finish();
    return report;
}

}  // namespace tetstream
