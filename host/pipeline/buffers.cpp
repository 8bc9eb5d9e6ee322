// buffers.cpp: sizing and reordering of the pipeline's structure-of-arrays buffers.
#include "pipeline/stages.hpp"

namespace simfilter::pipeline {

namespace {
template <class T>
void permute_one(std::vector<T>& v, const std::vector<std::uint32_t>& perm, std::size_t width) {
  if (v.empty()) return;
  std::vector<T> out(perm.size() * width);
  for (std::size_t k = 0; k < perm.size(); ++k)
    for (std::size_t c = 0; c < width; ++c) out[k * width + c] = v[perm[k] * width + c];
  v.swap(out);
}
}  // namespace

void Buffers::resize(std::size_t count, int g) {
  n = count;
  grid = g;
  for (auto* v : {&px, &py, &pz, &sx, &sy, &sz, &vx, &vy, &vz, &nx, &ny, &nz, &t1x, &t1y, &t1z, &ox,
                  &oy, &oz, &wsum})
    v->assign(count, 0.f);
  flags.assign(count, 0);
  ncand.assign(count, 0);
  desc.assign(count * static_cast<std::size_t>(g) * static_cast<std::size_t>(g), 0.f);
  input_index.resize(count);
}

void Buffers::permute(const std::vector<std::uint32_t>& perm) {
  for (auto* v : {&px, &py,  &pz,  &sx,  &sy,  &sz,  &vx,  &vy, &vz, &nx, &ny,
                  &nz, &t1x, &t1y, &t1z, &inx, &iny, &inz, &ox, &oy, &oz, &wsum})
    permute_one(*v, perm, 1);
  permute_one(flags, perm, 1);
  permute_one(ncand, perm, 1);
  permute_one(input_index, perm, 1);
  permute_one(desc, perm, static_cast<std::size_t>(grid) * static_cast<std::size_t>(grid));
}

}  // namespace simfilter::pipeline
