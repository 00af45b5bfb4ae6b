#pragma once
// A 6-D KD-tree over (x, y, z, λ·r, λ·g, λ·b) for the colour-augmented nearest neighbour of
// Johnson & Kang (1999) and Korn et al. (2014): nanoflann behind a pImpl, the 6-D points stored
// once (they are derived, not the caller's data). Squared distances; ties go to the lower index.
// Private to registration/.
#include <cstddef>
#include <memory>

#include "synthreg/registration/cloud.hpp"

namespace synthreg::reg {

class ColorKdTree {
 public:
  /// `color_weight` λ: metres per unit of colour (colours in [0, 1]).
  ColorKdTree(const Cloud& cloud, double color_weight);
  ~ColorKdTree();
  ColorKdTree(const ColorKdTree&) = delete;
  ColorKdTree& operator=(const ColorKdTree&) = delete;

  /// Nearest target point to (p, λ·color) in 6-D; false for an empty tree.
  bool nearest(const Vec3d& p, const Vec3f& color, std::size_t& index, double& squared_distance_6d) const;
  /// nearest(), found faster when only a match within sqrt(max_squared_3d) in 3-D is of use: the
  /// search is bounded by max_squared_3d plus the largest colour gap to the target's colours, so
  /// it returns false only where nearest()'s point lies farther than that in 3-D, and otherwise
  /// the same point (which the caller still checks against the 3-D bound).
  bool nearest_within_3d(const Vec3d& p, const Vec3f& color, double max_squared_3d, std::size_t& index,
                         double& squared_distance_6d) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace synthreg::reg
