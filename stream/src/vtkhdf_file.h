// tetstream — a VTKHDF unstructured grid written one partition at a time.
//
// VTKHDF (VTK's HDF5 layout, version 1.0: what VTK 9.1's vtkHDFReader
// reads, and every later VTK) keeps an unstructured grid as partitions: the
// group /VTKHDF holds NumberOfPoints, NumberOfCells and
// NumberOfConnectivityIds (a value a partition), and the partitions' Points,
// Types, Offsets (NumberOfCells + 1 a partition, each partition's from 0),
// Connectivity (partition-local point numbers), PointData/NAME and
// CellData/NAME, one after the other. Every dataset here is chunked and
// extendible, so each partition is appended as it comes and memory holds a
// block of values, never an array.
//
// The file is written by path (HDF5 opens it itself): the caller passes an
// AtomicOutputFile's temporary and renames it when close() has returned.
// HDF5's errors never print; each one becomes an IoError naming `label`
// (the output) and what HDF5 said. Thread safety: one thread at a time (the
// Debian HDF5 library is not thread-safe: no two VtkHdfFile on two threads
// at once).
#pragma once
#include <cstdint>
#include <memory>
#include <string>

namespace tetstream::detail {

class VtkHdfFile {
public:
    enum class Type { u8, i32, i64, f64 };

    /// Creates `path` (truncated) with the group /VTKHDF (attributes Version
    /// 1.0, Type "UnstructuredGrid") and its groups PointData and CellData.
    VtkHdfFile(const std::string& path, std::string label);
    ~VtkHdfFile();
    VtkHdfFile(const VtkHdfFile&) = delete;
    VtkHdfFile& operator=(const VtkHdfFile&) = delete;

    /// A dataset `group`/`name` under /VTKHDF ("" for /VTKHDF itself), of
    /// rows of `columns` values of `type`, created empty; returns its handle
    /// for append(). `name` may not contain '/' nor be "." (IoError).
    /// `expected_rows` sizes its chunks (1 Ki to 64 Ki rows): a small file
    /// is not padded to a large chunk, nor a large one cut into small ones.
    std::size_t add_dataset(const std::string& group, const std::string& name, Type type, int columns,
                            std::uint64_t expected_rows);

    /// Appends `rows` rows (rows * columns values of the dataset's type,
    /// in memory order) to dataset `d`.
    void append(std::size_t d, const void* values, std::uint64_t rows);

    /// Rows appended to dataset `d` so far.
    std::uint64_t rows(std::size_t d) const;

    /// Flushes and closes the file; an error of any earlier step or of the
    /// close throws IoError. The destructor closes without checking.
    void close();

private:
    struct State;
    std::unique_ptr<State> state_;
    std::string label_;
};

}  // namespace tetstream::detail
