// The no-fit-polygon cache of the nester (see nest_internal.hpp): NFPs of the nesting shapes by
// exact Minkowski sums (weft/fab/exact.hpp), one per unordered pair and relative rotation step,
// mapped on use; the missing ones of a request computed in parallel (TBB). Millimetres.
#include <tbb/parallel_for.h>

#include <algorithm>

#include "nest_internal.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab::detail::nesting {

NfpUse NfpCache::use(int a, int oa, int b, int ob) const {
  const int sa = m_orients[a][oa].step, sb = m_orients[b][ob].step;
  if (sa < 0 || sb < 0) return {{a, oa, b, ob}, 0, 1};
  if (a < b) return {{a, 0, b, ((sb - sa) % m_R + m_R) % m_R}, sa, 1};
  return {{b, 0, a, ((sa - sb) % m_R + m_R) % m_R}, sb, -1};
}

std::vector<NfpKey> NfpCache::missing(std::vector<NfpKey> keys) const {
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end(), [](const NfpKey& x, const NfpKey& y) {
               return !(x < y) && !(y < x);
             }), keys.end());
  std::vector<NfpKey> missing;
  for (const NfpKey& k : keys)
    if (!m_cache.count(k)) missing.push_back(k);
  return missing;
}

void NfpCache::compute(const std::vector<NfpKey>& missing) {
  std::vector<PolygonWithHoles> out(missing.size());
  auto one = [&](size_t i) {
    const NfpKey& k = missing[i];
    out[i] = noFitPolygon(m_orients[k.a][k.oa].shape, m_orients[k.b][k.ob].shape);
  };
  if (missing.size() > 1 && m_arena) {
    m_arena->execute([&] { tbb::parallel_for(size_t(0), missing.size(), one); });
  } else {
    for (size_t i = 0; i < missing.size(); ++i) one(i);
  }
  for (size_t i = 0; i < missing.size(); ++i) {
    const Box b = boundingBox(out[i].outer);
    m_cache.emplace(missing[i], CachedNfp{std::move(out[i]), b});
  }
}

const CachedNfp* NfpCache::find(const NfpKey& key) const {
  auto it = m_cache.find(key);
  return it == m_cache.end() ? nullptr : &it->second;
}

// Computes the missing NFPs of `keys` (in parallel) and accounts their cost.
void Nester::ensureNfps(std::vector<NfpKey> keys) {
  const std::vector<NfpKey> missing = m_nfps.missing(std::move(keys));
  if (missing.empty()) return;
  const double t0 = elapsed(), w0 = work();
  m_nfps.compute(missing);
  m_res.nfpsComputed += (int)missing.size();
  m_res.secondsNfp += elapsed() - t0;
  m_nfpWork += work() - w0;
  m_res.workNfp = m_nfpWork;
}

// The cached NFP of (a, oa) fixed and (b, ob) moving and how to map it (computed if missing).
const CachedNfp& Nester::cachedNfp(int a, int oa, int b, int ob, NfpUse& u) {
  u = nfpUse(a, oa, b, ob);
  const CachedNfp* c = m_nfps.find(u.key);
  if (!c) {
    ensureNfps({u.key});
    c = m_nfps.find(u.key);
  }
  return *c;
}

}  // namespace weft::fab::detail::nesting
