// tetstream — conversions between OpenVDB grids shared by the files of
// GridSet (grid_set.cpp, widen_band.cpp); private to tetstream_grid_criteria.
#pragma once

#include "tetstream/criteria/grid_set.h"

#include <openvdb/openvdb.h>

#include <memory>

namespace tetstream::detail {

/// The grid with its values converted to TargetGrid's (exact from float to
/// double, and back for a grid that holds only floats), its topology,
/// transform, class and name kept.
template <class TargetGrid, class SourceGrid>
typename TargetGrid::Ptr converted(const SourceGrid& g) {
    auto tree = std::make_shared<typename TargetGrid::TreeType>(g.tree());
    typename TargetGrid::Ptr d = TargetGrid::create(tree);
    d->setTransform(g.transform().copy());
    d->setGridClass(g.getGridClass());
    d->setName(g.getName());
    return d;
}

template <class SourceGrid>
openvdb::DoubleGrid::Ptr to_double(const SourceGrid& g) {
    return converted<openvdb::DoubleGrid>(g);
}

/// The field's summary (level set or not, value range, voxel size) from
/// its scalar grid, after the grid is set or replaced.
void finish_scalar(Field& f);

}  // namespace tetstream::detail
