// The nanoflann adaptor over the SoA coordinate columns, and the k-d tree type built on it: the one
// spatial-search interface of the engine (nearest and radius search).
#pragma once

#include <lsproj/cloud.hpp>

#include <nanoflann.hpp>

namespace lsproj {

struct CloudAdaptor {
  CloudView cloud;
  std::size_t kdtree_get_point_count() const { return cloud.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return dim == 0 ? cloud.x[i] : dim == 1 ? cloud.y[i] : cloud.z[i];
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>,
                                                   CloudAdaptor, 3, std::size_t>;

// A tree built over a cloud, with the adaptor it reads kept beside it (the tree holds a reference).
struct CloudTree {
  explicit CloudTree(const CloudView& cloud, std::size_t leaf_size = 16)
      : adaptor{cloud}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size)) {
    tree.buildIndex();
  }
  CloudAdaptor adaptor;
  KdTree tree;
};

}  // namespace lsproj
