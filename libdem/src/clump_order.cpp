// SPDX-License-Identifier: BSD-3-Clause
// Storage order of the clumps. A step's loops run over clumps and spheres in slot order and each thread
// takes a range of slots, so slots that follow the scene in space keep a thread's work in its own cache and
// few contacts between the threads. A scene file lists its clumps however its author made them (the peer
// bed: layer by layer, x fastest), and in that order a second thread gained nothing on the N = 1,000 bed
// (RESULTS.md, "why the N = 1,000 bed gains nothing"). Sorted by space, the same bed ran 1.48x faster on
// two threads. Ids stay as given: every accessor and output maps them (world_impl.hpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

/// Spreads the low 21 bits of v so that two zero bits follow each one.
std::uint64_t spreadBits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

/// Applies a slot permutation (out[k] = v[order[k]]) to a per-clump array; arrays not sized per clump (an
/// unused optional one) stay as they are.
template <class V>
void permute(V& v, const std::vector<int>& order) {
  if (v.size() != order.size()) return;
  V out(v.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = v[static_cast<size_t>(order[k])];
  v.swap(out);
}

/// Indices [0, n) sorted by key(i), ties in index order.
template <class Key>
std::vector<int> sortedBy(int n, Key key) {
  std::vector<int> idx(static_cast<size_t>(n));
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return key(a) < key(b); });
  return idx;
}

}  // namespace

// Morton order in a cube around the centres: the curve's first split falls across the widest extent of
// the scene, so two threads get two slabs of it, and each later split halves a region again, so a
// thread's clumps stay compact at every scale. A function of the positions alone (no thread count).
std::vector<int> World::Impl::spaceFillingOrder() const {
  const int nc = numClumps();
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (int c = 0; c < nc; ++c) {
    if (!std::isfinite(pos[c].sum())) continue;
    lo = lo.cwiseMin(pos[c]);
    hi = hi.cwiseMax(pos[c]);
  }
  const double extent = (hi - lo).maxCoeff();
  std::vector<std::uint64_t> key(static_cast<size_t>(nc), 0);
  if (extent > 0.0 && std::isfinite(extent)) {
    const double scale = static_cast<double>((1 << 21) - 1) / extent;
    for (int c = 0; c < nc; ++c) {
      if (!std::isfinite(pos[c].sum())) continue;  // the run stops on it; it needs some place
      std::uint64_t k = 0;
      for (int a = 0; a < 3; ++a) {
        const double f = std::clamp((pos[c](a) - lo(a)) * scale, 0.0, static_cast<double>((1 << 21) - 1));
        k |= spreadBits(static_cast<std::uint64_t>(f)) << (2 - a);
      }
      key[static_cast<size_t>(c)] = k;
    }
  }
  // Equal keys (centres within 2^-21 of the extent) go by id, so the order does not depend on the slots
  // the clumps held before.
  return sortedBy(
      nc, [&](int c) { return std::pair<std::uint64_t, ClumpId>(key[static_cast<size_t>(c)], idOf(c)); });
}

void World::Impl::reorderClumps(const std::vector<int>& order) {
  const int nc = numClumps(), ns = numSpheres();
  // The histories leave the lists in the old sphere slots and come back through the next rebuild.
  if (!pair_i.empty() || !wpair_s.empty()) saveActiveContacts();

  std::vector<int> new_first(static_cast<size_t>(nc));
  std::vector<int> sphere_to(static_cast<size_t>(ns));  ///< new slot of each old sphere slot
  std::vector<int> sphere_from(static_cast<size_t>(ns));
  std::vector<ClumpId> new_sph_clump(static_cast<size_t>(ns));
  int at = 0;
  for (int k = 0; k < nc; ++k) {
    const int o = order[static_cast<size_t>(k)];
    new_first[static_cast<size_t>(k)] = at;
    const int count = shapes[static_cast<size_t>(clump_shape[static_cast<size_t>(o)])].count;
    for (int m = 0; m < count; ++m) {
      sphere_to[static_cast<size_t>(clump_first[static_cast<size_t>(o)] + m)] = at + m;
      sphere_from[static_cast<size_t>(at + m)] = clump_first[static_cast<size_t>(o)] + m;
      new_sph_clump[static_cast<size_t>(at + m)] = k;
    }
    at += count;
  }

  std::vector<ClumpId> ids(static_cast<size_t>(nc));
  for (int k = 0; k < nc; ++k) ids[static_cast<size_t>(k)] = idOf(order[static_cast<size_t>(k)]);
  std::vector<int> sids(static_cast<size_t>(ns));
  for (int s = 0; s < ns; ++s) sids[static_cast<size_t>(s)] = sphereIdOf(sphere_from[static_cast<size_t>(s)]);

  auto perClump = [&](auto&... v) { (permute(v, order), ...); };
  perClump(pos, vel, ang_mom, omega, force, torque, orient, mass, inv_mass, moments, inv_moments, rigid_axis,
           clump_shape, clump_material, ref_pos, ref_angle, ref_orient, ext_force, ext_torque);
  permute(sph_pos, sphere_from);
  permute(sph_rad, sphere_from);
  clump_first.assign(new_first.begin(), new_first.end());
  sph_clump.assign(new_sph_clump.begin(), new_sph_clump.end());

  bool identity = true;
  for (int k = 0; k < nc && identity; ++k) identity = ids[static_cast<size_t>(k)] == k;
  if (identity) {
    for (auto* v : {&clump_id, &clump_slot, &sphere_id, &sphere_slot}) freeMemory(*v);
  } else {
    clump_id = std::move(ids);
    clump_slot.assign(static_cast<size_t>(nc), 0);
    for (int k = 0; k < nc; ++k) clump_slot[static_cast<size_t>(clump_id[static_cast<size_t>(k)])] = k;
    sphere_id = std::move(sids);
    sphere_slot.assign(static_cast<size_t>(ns), 0);
    for (int s = 0; s < ns; ++s) sphere_slot[static_cast<size_t>(sphere_id[static_cast<size_t>(s)])] = s;
  }

  // Saved contacts in the new slots. A pair's owner is the larger sphere, ties the lower slot, so a tie
  // may change hands: its springs are then seen from the other sphere and change sign (the tangential and
  // rolling springs and the bond's shear act on the first body of the pair).
  auto remapPairs = [&](std::vector<int>& a, std::vector<int>& b, auto&& flip) {
    const int n = static_cast<int>(a.size());
    std::vector<std::uint8_t> swapped(static_cast<size_t>(n), 0);
    for (int p = 0; p < n; ++p) {
      int i = sphere_to[static_cast<size_t>(a[p])], j = sphere_to[static_cast<size_t>(b[p])];
      if (!ownsPair(i, j, sph_rad)) {
        std::swap(i, j);
        swapped[static_cast<size_t>(p)] = 1;
      }
      a[p] = i;
      b[p] = j;
    }
    const std::vector<int> by = sortedBy(n, [&](int p) { return std::pair<int, int>(a[p], b[p]); });
    permute(a, by);
    permute(b, by);
    permute(swapped, by);
    flip(by, swapped);
  };
  auto flipVec = [](std::vector<Vec3>& v, const std::vector<int>& by, const std::vector<std::uint8_t>& sw) {
    permute(v, by);
    for (size_t p = 0; p < v.size() && p < sw.size(); ++p)
      if (sw[p]) v[p] = -v[p];
  };
  remapPairs(old_i, old_j, [&](const std::vector<int>& by, const std::vector<std::uint8_t>& sw) {
    flipVec(old_shear, by, sw);
    flipVec(old_roll, by, sw);
  });
  remapPairs(old_bi, old_bj, [&](const std::vector<int>& by, const std::vector<std::uint8_t>& sw) {
    permute(old_bstate, by);
    for (size_t p = 0; p < old_bstate.size(); ++p)
      if (sw[p]) {
        old_bstate[p].fs = -old_bstate[p].fs;
        old_bstate[p].us_kelvin = -old_bstate[p].us_kelvin;
      }
  });
  for (auto& s : old_ws) s = sphere_to[static_cast<size_t>(s)];
  {
    const std::vector<int> by = sortedBy(static_cast<int>(old_ws.size()),
                                         [&](int p) { return std::pair<int, int>(old_ws[p], old_ww[p]); });
    permute(old_ws, by);
    permute(old_ww, by);
    permute(old_wshear, by);
    permute(old_wroll, by);
  }

  // The lists named the old slots: the next rebuild makes new ones from the saved contacts alone.
  for (auto* v : {&pair_i, &pair_j, &wpair_s, &wpair_w}) v->clear();
  pair_active.clear();
  wpair_active.clear();
  pair_live.clear();
  dirty = true;
  split.setOrder({});
  layoutShapes();
}

void World::Impl::layoutShapes() {
  const int nc = numClumps();
  std::vector<std::uint8_t> placed(shapes.size(), 0);
  std::vector<Vec3> body;
  std::vector<double> radius;
  body.reserve(shape_body.size());
  radius.reserve(shape_radius.size());
  auto place = [&](size_t id) {
    if (placed[id]) return;
    placed[id] = 1;
    ShapeData& shape = shapes[id];
    const auto from = static_cast<std::ptrdiff_t>(shape.first);
    shape.first = static_cast<int>(body.size());
    body.insert(body.end(), shape_body.begin() + from, shape_body.begin() + from + shape.count);
    radius.insert(radius.end(), shape_radius.begin() + from, shape_radius.begin() + from + shape.count);
  };
  for (int c = 0; c < nc; ++c) place(static_cast<size_t>(clump_shape[static_cast<size_t>(c)]));
  for (size_t id = 0; id < shapes.size(); ++id) place(id);
  shape_body = std::move(body);
  shape_radius = std::move(radius);
  resizeTight(clump_body, static_cast<size_t>(nc));
  resizeTight(clump_reach, static_cast<size_t>(nc));
  for (int c = 0; c < nc; ++c) {
    const ShapeData& shape = shapes[static_cast<size_t>(clump_shape[static_cast<size_t>(c)])];
    clump_body[static_cast<size_t>(c)] = shape.first;
    clump_reach[static_cast<size_t>(c)] = shape.max_offset;
  }
}

void World::Impl::placeIdsInSlots(const std::vector<ClumpId>& ids_by_slot) {
  std::vector<int> order(ids_by_slot.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = slotOf(ids_by_slot[k]);
  reorderClumps(order);
}

void World::Impl::runPendingSort() {
  sort_pending = false;
  reorderClumps(spaceFillingOrder());  // the step's broad phase then builds the lists in the new slots
}

// Deferred to the next step, so that queries until then (contacts and their forces, energies) see the
// lists of the last step; a checkpoint written meanwhile records the request.
void World::sortClumps() { impl_->sort_pending = true; }

}  // namespace clumpkit::dem
