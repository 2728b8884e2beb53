#pragma once

// STL
#include <algorithm>
#include <tuple>
#include <vector>

namespace v2x_perception
{
/*! A gated candidate pair: (cost, index in the first set, index in the second set). */
using CandidatePair = std::tuple<double, size_t, size_t>;

/*!
 * Global nearest neighbour: the pairs sorted best (lowest cost) first, each element of either set
 * used at most once. Ties go to the lower indices (the tuple order), so the result does not depend
 * on the order the pairs were found in.
 * @param[in,out] pairs gated candidates; sorted on return.
 * @return match[i] = the index in the second set paired with i, or -1.
 */
inline std::vector<int> greedyAssign(std::vector<CandidatePair>& pairs, size_t n_first, size_t n_second)
{
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> match(n_first, -1);
  std::vector<char> used(n_second, 0);
  for (const auto& [cost, i, j] : pairs)
  {
    (void)cost;
    if (match[i] >= 0 || used[j])
      continue;
    match[i] = static_cast<int>(j);
    used[j] = 1;
  }
  return match;
}

}  // namespace v2x_perception
