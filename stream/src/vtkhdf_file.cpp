// tetstream — VTKHDF unstructured grid, a partition at a time; see
// vtkhdf_file.h. Layout: VTK's "VTKHDF File Format" page, version 1.0.
#include "vtkhdf_file.h"

#include <hdf5.h>

#include <array>
#include <utility>
#include <vector>

#include "tetstream/stream/tets_file.h"

namespace tetstream::detail {
namespace {

/// An HDF5 identifier closed by its own function when it goes.
class Handle {
public:
    Handle() = default;
    Handle(hid_t id, herr_t (*closer)(hid_t)) : id_(id), close_(closer) {}
    Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
    Handle& operator=(Handle&& o) noexcept {
        std::swap(id_, o.id_);
        std::swap(close_, o.close_);
        return *this;
    }
    ~Handle() {
        if (id_ >= 0) close_(id_);
    }
    hid_t get() const { return id_; }
    /// Closes now, reporting failure (a flush that failed at the close).
    bool close() { return id_ < 0 || close_(std::exchange(id_, H5I_INVALID_HID)) >= 0; }

private:
    hid_t id_ = H5I_INVALID_HID;
    herr_t (*close_)(hid_t) = nullptr;
};

/// What HDF5's error stack says, most specific first, and clears it.
std::string hdf5_error() {
    std::string text;
    H5Ewalk2(
        H5E_DEFAULT, H5E_WALK_UPWARD,
        [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
            auto& s = *static_cast<std::string*>(out);
            if (n == 0 && e->desc) s = e->desc;
            return 0;
        },
        &text);
    H5Eclear2(H5E_DEFAULT);
    return text.empty() ? "no detail from HDF5" : text;
}

/// A value type's HDF5 types: in the file (little-endian, as VTK writes)
/// and in memory.
struct Hdf5Types {
    hid_t file, memory;
};

Hdf5Types hdf5_types(VtkHdfFile::Type t) {
    switch (t) {
        case VtkHdfFile::Type::u8:
            return {H5T_STD_U8LE, H5T_NATIVE_UINT8};
        case VtkHdfFile::Type::i32:
            return {H5T_STD_I32LE, H5T_NATIVE_INT32};
        case VtkHdfFile::Type::i64:
            return {H5T_STD_I64LE, H5T_NATIVE_INT64};
        case VtkHdfFile::Type::f64:
            break;
    }
    return {H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE};
}

// Rows a chunk: at most 64 Ki (512 KiB of Int64, 1.5 MiB of points), with
// a chunk cache of 4 MiB a dataset, so that appends that end inside a chunk
// finish it in the cache rather than reading it back.
constexpr hsize_t kMinChunkRows = 1 << 10, kMaxChunkRows = 1 << 16;
constexpr std::size_t kChunkCacheBytes = std::size_t(4) << 20;

hsize_t chunk_rows(std::uint64_t expected) {
    hsize_t rows = kMinChunkRows;
    while (rows < expected && rows < kMaxChunkRows)
        rows *= 2;
    return rows;
}

}  // namespace

struct VtkHdfFile::State {
    struct Dataset {
        Handle id;
        Type type;
        int columns;
        std::uint64_t rows = 0;
    };
    Handle file, root, point_data, cell_data;
    std::vector<Dataset> datasets;
};

VtkHdfFile::VtkHdfFile(const std::string& path, std::string label)
    : state_(std::make_unique<State>()), label_(std::move(label)) {
    // Library code prints nothing: HDF5's own report of each error is off,
    // its stack read by hdf5_error() instead.
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    auto check = [&](hid_t id, const char* what) {
        if (id < 0) throw IoError(label_ + ": HDF5 cannot " + what + ": " + hdf5_error());
        return id;
    };
    State& s = *state_;
    s.file =
        Handle(check(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "create the file"), H5Fclose);
    s.root = Handle(
        check(H5Gcreate2(s.file.get(), "VTKHDF", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "create the group /VTKHDF"),
        H5Gclose);
    const std::array<hsize_t, 1> two{2};
    const Handle version_space(check(H5Screate_simple(1, two.data(), nullptr), "make a dataspace"), H5Sclose);
    const Handle version(
        check(H5Acreate2(s.root.get(), "Version", H5T_STD_I64LE, version_space.get(), H5P_DEFAULT, H5P_DEFAULT),
              "create the attribute Version"),
        H5Aclose);
    const std::array<std::int64_t, 2> one_zero{1, 0};
    if (H5Awrite(version.get(), H5T_NATIVE_INT64, one_zero.data()) < 0) check(-1, "write the attribute Version");
    static constexpr char kType[] = "UnstructuredGrid";
    const Handle string_type(check(H5Tcopy(H5T_C_S1), "make a string type"), H5Tclose);
    if (H5Tset_size(string_type.get(), sizeof kType - 1) < 0 || H5Tset_strpad(string_type.get(), H5T_STR_NULLPAD) < 0)
        check(-1, "make a string type");
    const Handle scalar(check(H5Screate(H5S_SCALAR), "make a dataspace"), H5Sclose);
    const Handle type(check(H5Acreate2(s.root.get(), "Type", string_type.get(), scalar.get(), H5P_DEFAULT, H5P_DEFAULT),
                            "create the attribute Type"),
                      H5Aclose);
    if (H5Awrite(type.get(), string_type.get(), kType) < 0) check(-1, "write the attribute Type");
    s.point_data = Handle(check(H5Gcreate2(s.root.get(), "PointData", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                                "create the group /VTKHDF/PointData"),
                          H5Gclose);
    s.cell_data = Handle(check(H5Gcreate2(s.root.get(), "CellData", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               "create the group /VTKHDF/CellData"),
                         H5Gclose);
}

VtkHdfFile::~VtkHdfFile() = default;

std::size_t VtkHdfFile::add_dataset(const std::string& group, const std::string& name, Type type, int columns,
                                    std::uint64_t expected_rows) {
    const std::string where = "/VTKHDF/" + (group.empty() ? "" : group + "/") + name;
    if (name.empty() || name == "." || name.find('/') != std::string::npos)
        throw IoError(label_ + ": '" + name + "' cannot name an HDF5 dataset (" + where + ")");
    State& s = *state_;
    const hid_t loc = group == "PointData"  ? s.point_data.get()
                      : group == "CellData" ? s.cell_data.get()
                                            : s.root.get();
    const int rank = columns == 1 ? 1 : 2;
    const std::array<hsize_t, 2> empty{0, hsize_t(columns)}, unlimited{H5S_UNLIMITED, hsize_t(columns)},
        chunk{chunk_rows(expected_rows), hsize_t(columns)};
    const Handle space(H5Screate_simple(rank, empty.data(), unlimited.data()), H5Sclose);
    const Handle create(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    const Handle access(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose);
    if (space.get() < 0 || create.get() < 0 || access.get() < 0 || H5Pset_chunk(create.get(), rank, chunk.data()) < 0 ||
        H5Pset_chunk_cache(access.get(), 521, kChunkCacheBytes, 1.0) < 0)
        throw IoError(label_ + ": HDF5 cannot lay out " + where + ": " + hdf5_error());
    const hid_t d =
        H5Dcreate2(loc, name.c_str(), hdf5_types(type).file, space.get(), H5P_DEFAULT, create.get(), access.get());
    if (d < 0) throw IoError(label_ + ": HDF5 cannot create " + where + ": " + hdf5_error());
    s.datasets.push_back({Handle(d, H5Dclose), type, columns});
    return s.datasets.size() - 1;
}

void VtkHdfFile::append(std::size_t index, const void* values, std::uint64_t rows) {
    if (rows == 0) return;
    State::Dataset& d = state_->datasets.at(index);
    const int rank = d.columns == 1 ? 1 : 2;
    const std::array<hsize_t, 2> size{d.rows + rows, hsize_t(d.columns)}, start{d.rows, 0},
        count{rows, hsize_t(d.columns)};
    bool ok = H5Dset_extent(d.id.get(), size.data()) >= 0;
    const Handle file_space(ok ? H5Dget_space(d.id.get()) : H5I_INVALID_HID, H5Sclose);
    const Handle memory_space(ok ? H5Screate_simple(rank, count.data(), nullptr) : H5I_INVALID_HID, H5Sclose);
    ok =
        ok && file_space.get() >= 0 && memory_space.get() >= 0 &&
        H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) >= 0 &&
        H5Dwrite(d.id.get(), hdf5_types(d.type).memory, memory_space.get(), file_space.get(), H5P_DEFAULT, values) >= 0;
    if (!ok) throw IoError(label_ + ": HDF5 write failed (disk full?): " + hdf5_error());
    d.rows += rows;
}

std::uint64_t VtkHdfFile::rows(std::size_t d) const {
    return state_->datasets.at(d).rows;
}

void VtkHdfFile::close() {
    State& s = *state_;
    bool ok = true;
    for (State::Dataset& d : s.datasets)
        ok = d.id.close() && ok;
    ok = s.point_data.close() && ok;
    ok = s.cell_data.close() && ok;
    ok = s.root.close() && ok;
    ok = ok && H5Fflush(s.file.get(), H5F_SCOPE_GLOBAL) >= 0;
    ok = s.file.close() && ok;
    if (!ok) throw IoError(label_ + ": HDF5 could not finish the file (disk full?): " + hdf5_error());
}

}  // namespace tetstream::detail
