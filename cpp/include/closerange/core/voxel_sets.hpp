#pragma once
//! Set arithmetic and geometry of VoxelMasks on a Lattice (what pictures, recordings and the
//! Python API read from a frame's sets).
#include <closerange/core/lattice.hpp>
#include <closerange/core/types.hpp>

namespace closerange {

//! The centres (N, 3) [m] in B of the members of `mask`, in Lattice::index order.
//! Throws std::invalid_argument when the mask's size is not the lattice's.
Points3 centres(const Lattice& lattice, const VoxelMask& mask);

//! The members of `a` that are not in `b` (a ∖ b), as 0 / 1. Throws std::invalid_argument when
//! the sizes differ.
VoxelMask difference(const VoxelMask& a, const VoxelMask& b);

}  // namespace closerange
