// tetstream — a .vtu file's arrays read in order, in bounded memory; see
// vtu_arrays.h.
#include "vtu_arrays.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <utility>

namespace tetstream::detail {
namespace {

constexpr std::uint64_t kMostBlock = std::uint64_t(64) << 20;

const std::string kVtuBound =
    ": an import in bounded memory reads .vtu arrays in binary (appended or inline, raw or base64, uncompressed "
    "or zlib); import without a memory bound reads the others";

/// A .vtu file's XML without its inline arrays' contents (the file's
/// bytes up to the '_' that starts its appended data, or all of them where
/// there is none), and where in the file each part of it is.
struct VtuXml {
    std::string text;
    std::vector<std::pair<std::size_t, std::uint64_t>> removed;  // from this text byte on: bytes removed before it
    std::map<std::size_t, std::uint64_t> contents;  // an open tag's end in `text`: its content's byte in the file
    bool appended = false;                          // text ends with <AppendedData ...>_
    /// The file's byte of `text`'s byte `at`.
    std::uint64_t file_byte(std::size_t at) const {
        auto it = std::upper_bound(removed.begin(), removed.end(), std::make_pair(at, ~std::uint64_t(0)));
        return at + (it == removed.begin() ? 0 : std::prev(it)->second);
    }
};

/// Whether `text` ends with a tag named `name` (its '>' the last byte).
bool ends_with_tag(const std::string& text, const char* name) {
    const std::size_t open = text.rfind('<');
    return open != std::string::npos && text.compare(open, std::strlen(name), name) == 0;
}

/// Reads `path` once, in order, keeping its XML (at most 64 MiB of it) and
/// skipping the contents of its inline DataArrays, to read later from
/// their bytes.
VtuXml scan_vtu(const std::string& path) {
    StreamReader in(path);
    VtuXml x;
    const std::string close = "</DataArray";
    std::uint64_t removed = 0;
    char c;
    while (in.next(c)) {
        x.text += c;
        if (x.text.size() > (std::size_t(64) << 20))
            fail_at(path, in.offset(), "more than 64 MiB of XML outside its arrays" + kVtuBound);
        if (x.appended && c == '_') return x;
        if (c != '>' || x.appended) continue;
        if (ends_with_tag(x.text, "<AppendedData")) x.appended = true;
        if (!ends_with_tag(x.text, "<DataArray") || x.text[x.text.size() - 2] == '/') continue;
        // An inline array: its content skipped up to its closing tag.
        x.contents[x.text.size()] = in.offset();
        const std::uint64_t start = in.offset();
        std::size_t matched = 0;
        while (matched < close.size()) {
            if (!in.next(c)) fail_at(path, start, "a DataArray has no end");
            matched = c == close[matched] ? matched + 1 : c == close[0] ? 1 : 0;
        }
        removed += in.offset() - start - close.size();
        x.text += close;
        x.removed.emplace_back(x.text.size() - close.size(), removed);
    }
    return x;
}

/// The DataArray whose tag starts at `at`.
VtuArray vtu_array(const std::string& path, const VtuXml& x, std::size_t at) {
    const std::string& d = x.text;
    VtuArray a;
    a.tag = x.file_byte(at);
    a.name = xml_attribute_value(d, at, "Name");
    a.type = xml_attribute_value(d, at, "type");
    a.format = xml_attribute_value(d, at, "format");
    const std::string components = xml_attribute_value(d, at, "NumberOfComponents");
    a.components = components.empty() ? 1 : std::atoi(components.c_str());
    if (a.format == "appended") {
        const std::string v = xml_attribute_value(d, at, "offset");
        auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), a.offset);
        if (v.empty() || ec != std::errc() || p != v.data() + v.size())
            fail_at(path, a.tag, "DataArray " + a.name + ": attribute offset is missing or not a number");
    } else if (const auto content = x.contents.find(d.find('>', at) + 1); content != x.contents.end()) {
        a.content = content->second;
    }
    return a;
}

/// The arrays of the section whose tag starts at `section` (none where it
/// is npos), up to `close` or the tag's own end.
std::vector<VtuArray> vtu_arrays(const std::string& path, const VtuXml& x, std::size_t section, const char* close) {
    const std::string& d = x.text;
    std::vector<VtuArray> arrays;
    if (section == std::string::npos) return arrays;
    const std::size_t open_end = d.find('>', section);
    const std::size_t end = open_end == std::string::npos ? d.size()
                            : d[open_end - 1] == '/'      ? open_end
                                                          : std::min(d.find(close, section), d.size());
    for (std::size_t a = d.find("<DataArray", section); a < end; a = d.find("<DataArray", a + 1))
        arrays.push_back(vtu_array(path, x, a));
    return arrays;
}

/// The array of `arrays` named `name`, or a failure naming `section`.
const VtuArray& vtu_named(const std::string& path, const std::vector<VtuArray>& arrays, const std::string& name,
                          std::uint64_t section) {
    for (const VtuArray& a : arrays)
        if (a.name == name) return a;
    fail_at(path, section, "no DataArray " + name + " in <Cells>");
}

/// A count attribute of the tag at `at`.
std::uint64_t vtu_count(const std::string& path, const VtuXml& x, std::size_t at, const char* name) {
    const std::string v = xml_attribute_value(x.text, at, name);
    std::uint64_t n = 0;
    auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
    if (v.empty() || ec != std::errc() || p != v.data() + v.size())
        fail_at(path, x.file_byte(at), std::string("attribute ") + name + " is missing or not a number");
    return n;
}

/// The VTKFile tag's settings: the type, the compressor, the byte order
/// and the header type, with the in-memory reader's rules.
void read_vtu_file_tag(const std::string& path, const VtuXml& x, VtuHead& h) {
    const std::string& d = x.text;
    const std::size_t file = d.find("<VTKFile");
    if (file == std::string::npos) fail_at(path, 0, "not a VTK XML file");
    const std::uint64_t at = x.file_byte(file);
    if (xml_attribute_value(d, file, "type") != "UnstructuredGrid")
        fail_at(path, at, "not an UnstructuredGrid .vtu file");
    const std::string compressor = xml_attribute_value(d, file, "compressor");
    if (!compressor.empty() && compressor != "vtkZLibDataCompressor")
        fail_at(path, at,
                "compressor " + compressor +
                    " is not supported (vtkZLibDataCompressor is: write the file with zlib or uncompressed)");
    h.compressed = !compressor.empty();
    if (xml_attribute_value(d, file, "byte_order") == "BigEndian")
        fail_at(path, at, "big-endian .vtu files are not supported");
    h.header64 = xml_attribute_value(d, file, "header_type") == "UInt64";
}

}  // namespace

VtuHead read_vtu_head(const std::string& path) {
    const VtuXml x = scan_vtu(path);
    const std::string& d = x.text;
    VtuHead h;
    h.file_bytes = std::filesystem::file_size(path);
    read_vtu_file_tag(path, x, h);
    const std::size_t piece = d.find("<Piece");
    if (piece == std::string::npos) fail_at(path, 0, "no <Piece>");
    if (d.find("<Piece", piece + 1) != std::string::npos)
        fail_at(path, x.file_byte(piece), "more than one <Piece> is not supported");
    h.points = vtu_count(path, x, piece, "NumberOfPoints");
    h.cells = vtu_count(path, x, piece, "NumberOfCells");
    if (h.points > h.file_bytes || h.cells > h.file_bytes)
        fail_at(path, x.file_byte(piece), "point or cell count exceeds the file");
    const std::size_t appended = d.find("<AppendedData");
    if (x.appended) {
        const std::string e = xml_attribute_value(d, appended, "encoding");
        if (e != "raw" && e != "base64")
            fail_at(path, x.file_byte(appended),
                    "appended data encoding '" + e + "' is not supported (raw and base64 are)");
        h.appended_base64 = e == "base64";
        h.base = x.file_byte(d.size());
    }
    const std::size_t points = d.find("<Points", piece), cells = d.find("<Cells", piece);
    if (points == std::string::npos || cells == std::string::npos)
        fail_at(path, x.file_byte(piece), "no <Points> or no <Cells>");
    const std::size_t coordinates = d.find("<DataArray", points);
    if (coordinates == std::string::npos || coordinates > appended)
        fail_at(path, x.file_byte(points), "no DataArray in <Points>");
    h.coordinates = vtu_array(path, x, coordinates);
    const std::vector<VtuArray> cell_arrays = vtu_arrays(path, x, cells, "</Cells>");
    h.offsets = vtu_named(path, cell_arrays, "offsets", x.file_byte(cells));
    h.types = vtu_named(path, cell_arrays, "types", x.file_byte(cells));
    h.connectivity = vtu_named(path, cell_arrays, "connectivity", x.file_byte(cells));
    h.point_data = vtu_arrays(path, x, d.find("<PointData", piece), "</PointData>");
    h.cell_data = vtu_arrays(path, x, d.find("<CellData", piece), "</CellData>");
    return h;
}

void ArrayBytes::skip(std::uint64_t bytes) {
    if (!base64_) return file_.seek(file_.offset() + bytes);
    for (std::uint64_t groups = (bytes + 2) / 3; groups; --groups)
        decode_group();
    at_ = have_ = 0;
}

void ArrayBytes::decode_group() {
    int digits[4], pad = 0;
    for (int i = 0; i < 4; ++i) {
        char c;
        do
            c = file_.byte(what_);
        while (std::isspace(static_cast<unsigned char>(c)));
        digits[i] = c == '=' ? 0 : base64_digit(c);
        if (c == '=' ? i < 2 : digits[i] < 0 || pad)
            fail_at(path_, file_.offset() - 1, what_ + ": '" + std::string(1, c) + "' where base64 was expected");
        pad += c == '=';
    }
    const std::uint32_t bits = std::uint32_t(digits[0]) << 18 | std::uint32_t(digits[1]) << 12 |
                               std::uint32_t(digits[2]) << 6 | std::uint32_t(digits[3]);
    group_[0] = char(bits >> 16), group_[1] = char(bits >> 8 & 0xFF), group_[2] = char(bits & 0xFF);
    have_ = std::size_t(3 - pad), at_ = 0;
}

// Reads the array's header: its byte count, or its compressed blocks'.
VtuValues::VtuValues(const std::string& path, const VtuHead& head, const VtuArray& a, std::uint64_t values)
    : path_(path),
      what_("DataArray " + a.name),
      type_(vtk_type(a.type)),
      header64_(head.header64),
      data_(path, start(path, head, a), a.format == "binary" || head.appended_base64, what_) {
    if (!type_.bytes) fail_at(path, a.tag, what_ + ": type " + a.type + " is not supported");
    const std::uint64_t at = data_.offset(), size = static_cast<std::uint64_t>(type_.bytes);
    // What the rest of the file can hold: a bound for counts.
    const std::uint64_t room = data_.base64() ? (head.file_bytes - at) / 4 * 3 : head.file_bytes - at;
    const std::uint64_t bytes = head.compressed ? open_blocks(values * size, room) : header_value();
    if (values ? bytes / size != values || bytes % size : bytes % size)
        fail_at(path, at,
                what_ + " has the wrong size: " + std::to_string(bytes) + " bytes" +
                    (values ? ", for " + std::to_string(values) + " values of " + a.type : " of " + a.type));
    if (!head.compressed && bytes > room)
        fail_at(path, at, what_ + " of " + std::to_string(bytes) + " bytes exceeds the file");
    count_ = bytes / size;
}

std::uint64_t VtuValues::whole(double most) {
    const std::uint64_t at = offset();
    const double v = next();
    if (!(v >= 0 && v <= most && v == std::floor(v)))
        fail(at, "value " + std::to_string(read_ - 1) + " is not a whole number in 0.." +
                     std::to_string(static_cast<std::uint64_t>(most)));
    return static_cast<std::uint64_t>(v);
}

/// The file's byte the array's data starts at.
std::uint64_t VtuValues::start(const std::string& path, const VtuHead& head, const VtuArray& a) {
    const std::string what = "DataArray " + a.name;
    if (a.format == "binary") {
        if (!a.content) fail_at(path, a.tag, what + " has no content");
        return a.content;
    }
    if (a.format != "appended") fail_at(path, a.tag, what + " is format=\"" + a.format + "\"" + kVtuBound);
    if (!head.base) fail_at(path, a.tag, what + " is appended, and the file has no <AppendedData>");
    if (a.offset >= head.file_bytes - head.base) fail_at(path, a.tag, what + ": its offset lies beyond the file");
    return head.base + a.offset;
}

/// Reads a compressed array's header counts; the compressed sizes are
/// read beside the blocks, by a second reader. Returns the bytes.
std::uint64_t VtuValues::open_blocks(std::uint64_t most, std::uint64_t room) {
    const std::uint64_t at = data_.offset(), h = header64_ ? 8 : 4;
    char counts[24];
    data_.read(counts, 3 * h);
    try {
        // Deflate's best ratio is 1032 to 1: a bound for an array given no count.
        const std::uint64_t inflated = room > std::numeric_limits<std::uint64_t>::max() / 2048
                                           ? std::numeric_limits<std::uint64_t>::max() / 2
                                           : room * 1032;
        blocks_ = vtk_blocks(std::string_view(counts, 3 * h), header64_, most ? most : inflated);
    } catch (const VtkBinaryError& e) {
        fail(at, e.what);
    }
    if (blocks_.size > kMostBlock)
        fail(at, "has compressed blocks of " + std::to_string(blocks_.size) +
                     " bytes: an import in bounded memory reads blocks of at most 64 MiB");
    if (blocks_.count > room / h) fail(at, "has more blocks than the file holds");
    sizes_ = std::make_unique<ArrayBytes>(path_, data_.offset(), data_.base64(), what_);
    data_.skip(blocks_.count * h);
    block_offset_ = data_.offset();
    return blocks_.total;
}

void VtuValues::inflate_next() {
    block_offset_ = data_.offset();
    if (block_index_ == blocks_.count) fail(block_offset_, "ends inside its last compressed block");
    const std::uint64_t bytes = blocks_.block_bytes(block_index_);
    const std::uint64_t packed = header64_ ? sizes_->value<std::uint64_t>() : sizes_->value<std::uint32_t>();
    if (packed > bytes + bytes / 64 + 1024)  // zlib expands incompressible data by a little
        fail(block_offset_, "has a compressed block larger than zlib makes of its bytes");
    packed_.resize(static_cast<std::size_t>(packed));
    data_.read(packed_.data(), packed_.size());
    block_.resize(static_cast<std::size_t>(bytes));
    try {
        vtk_inflate_block(std::string_view(packed_.data(), packed_.size()), block_.data(), bytes, block_index_);
    } catch (const VtkBinaryError& e) {
        fail(block_offset_, e.what);
    }
    ++block_index_;
    block_at_ = 0;
}

}  // namespace tetstream::detail
