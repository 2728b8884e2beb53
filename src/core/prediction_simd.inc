// Part of occupancy_predictor.cpp (inside its anonymous namespace; included by it alone, so the
// compiler sees these helpers where they are used): rounding helpers, the 4-lane float/int vectors
// (GCC vector extensions, SSE2 packing where available), the band quantisation of 16 cells at a
// time and the combination of the static and dynamic layers.
bool finite(double v) { return std::isfinite(v); }

//! floor / ceil of x as an int, for |x| < 2^31 (no libm call without SSE4.1).
inline int floorInt(double x)
{
  const int i = static_cast<int>(x);
  return i - (x < i);
}
inline int ceilInt(double x)
{
  const int i = static_cast<int>(x);
  return i + (x > i);
}

//! Nearest integer, halves away from zero (symmetric: a centred kernel stays symmetric); |x| < 2^62.
inline double roundSym(double x)
{
  const double r = static_cast<double>(static_cast<int64_t>(std::fabs(x) + 0.5));
  return x < 0.0 ? -r : r;
}

// --- four float lanes (GCC/Clang vector extensions: SSE2 on x86-64, NEON on ARM) ---------------
using V4f = float __attribute__((vector_size(16)));
using V4i = int32_t __attribute__((vector_size(16)));

inline V4f load4(const float* p)
{
  V4f v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, V4f v) { std::memcpy(p, &v, sizeof v); }
inline V4f all4(float x) { return V4f{ x, x, x, x }; }
inline V4i all4i(int32_t x) { return V4i{ x, x, x, x }; }
//! m ? a : b per lane (m: all bits set or none).
inline V4f select4(V4i m, V4f a, V4f b) { return (V4f)((m & (V4i)a) | (~m & (V4i)b)); }
inline V4i select4i(V4i m, V4i a, V4i b) { return (m & a) | (~m & b); }
inline V4f min4(V4f a, V4f b) { return select4(a < b, a, b); }
inline V4f abs4(V4f a) { return (V4f)((V4i)a & all4i(0x7fffffff)); }

//! e^x per lane, relative error below 2e-7; x is clamped to [-87, 87] (Cephes' expf polynomial).
inline V4f exp4(V4f x)
{
  x = select4(x < all4(-87.0f), all4(-87.0f), x);
  x = select4(x > all4(87.0f), all4(87.0f), x);
  const V4f magic = all4(12582912.0f);  // 1.5 * 2^23: adding it rounds to an integer, kept in the low bits
  const V4f kt = x * 1.44269504088896341f + magic;
  const V4f n = kt - magic;
  const V4i ni = (V4i)kt - (V4i)magic;
  V4f r = x - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  V4f p = all4(1.9875691500e-4f);
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  return p * (V4f)((ni + 127) << 23);
}

//! Table 1 band per lane of a probability (never NaN); free_band below the first edge.
inline V4i bands4(V4f p, V4i free_band)
{
  const V4i m1 = p >= ProbabilityBands::kLowerEdge, m2 = p >= ProbabilityBands::kMediumEdge;
  const V4i m3 = p >= ProbabilityBands::kHighEdge, m4 = p >= ProbabilityBands::kCertainEdge;
  return free_band + (m1 & (ProbabilityBands::kLow - free_band)) +
         (m2 & (ProbabilityBands::kMedium - ProbabilityBands::kLow)) +
         (m3 & (ProbabilityBands::kHigh - ProbabilityBands::kMedium)) +
         (m4 & (ProbabilityBands::kCertain - ProbabilityBands::kHigh));
}

constexpr int kBlock = 16;  //!< cells per combine step; buffers read by it are padded by this much
const V4i kLane = { 0, 1, 2, 3 };

//! Band of the total occupancy 1 - |ns| nd (nd: product of 1 - p of the objects; ns: 1 - P_s, or -1
//! where the static layer is unknown: there the objects alone decide, and below band 20 the cell
//! stays unknown).
inline V4i totalBands4(V4f ns, V4f nd, V4i free_value)
{
  return bands4(1.0f - abs4(ns) * nd, free_value + ((ns < 0.0f) & (ProbabilityBands::kUnknown - free_value)));
}

//! dst[i] = keep[i] ? band[i] : dst[i] for the 16 cells of one block. room: cells writable at dst.
inline void storeBands16(int8_t* dst, std::ptrdiff_t room, const V4i (&band)[4], const V4i (&keep)[4])
{
#if defined(__SSE2__)
  if (room >= kBlock)
  {
    const __m128i b = _mm_packs_epi16(_mm_packs_epi32((__m128i)band[0], (__m128i)band[1]),
                                      _mm_packs_epi32((__m128i)band[2], (__m128i)band[3]));
    const __m128i k = _mm_packs_epi16(_mm_packs_epi32((__m128i)keep[0], (__m128i)keep[1]),
                                      _mm_packs_epi32((__m128i)keep[2], (__m128i)keep[3]));
    const __m128i old = _mm_loadu_si128(reinterpret_cast<const __m128i*>(dst));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), _mm_or_si128(_mm_and_si128(k, b), _mm_andnot_si128(k, old)));
    return;
  }
#endif
  for (int i = 0; i < kBlock && i < room; ++i)
    if (keep[i / 4][i % 4])
      dst[i] = static_cast<int8_t>(band[i / 4][i % 4]);
}

#if defined(__SSE2__)
inline __m128i pack16(V4i a, V4i b, V4i c, V4i d)
{
  return _mm_packs_epi16(_mm_packs_epi32((__m128i)a, (__m128i)b), _mm_packs_epi32((__m128i)c, (__m128i)d));
}
#endif

/*!
 * 16 cells: dst[i] = keep[i] ? band(1 - |ns[i]| nd[i]) : dst[i] (see totalBands4). With SSE2 the
 * band is put together on the 16 packed bytes, from one comparison per band edge and lane.
 */
inline void storeTotalBands16(int8_t* dst, std::ptrdiff_t room, const V4f (&ns)[4], const V4f (&nd)[4],
                              const V4i (&keep)[4], int8_t free_value)
{
#if defined(__SSE2__)
  if (room >= kBlock)
  {
    V4f t[4];
    for (int q = 0; q < 4; ++q)
      t[q] = 1.0f - abs4(ns[q]) * nd[q];
    auto edge = [&](float e) { return pack16(t[0] >= e, t[1] >= e, t[2] >= e, t[3] >= e); };
    const __m128i unknown = pack16(ns[0] < 0.0f, ns[1] < 0.0f, ns[2] < 0.0f, ns[3] < 0.0f);
    const __m128i fb = _mm_or_si128(unknown, _mm_andnot_si128(unknown, _mm_set1_epi8(free_value)));  // -1 or free
    __m128i b = _mm_add_epi8(fb, _mm_and_si128(edge(ProbabilityBands::kLowerEdge),
                                               _mm_sub_epi8(_mm_set1_epi8(ProbabilityBands::kLow), fb)));
    b = _mm_add_epi8(b, _mm_and_si128(edge(ProbabilityBands::kMediumEdge),
                                      _mm_set1_epi8(ProbabilityBands::kMedium - ProbabilityBands::kLow)));
    b = _mm_add_epi8(b, _mm_and_si128(edge(ProbabilityBands::kHighEdge),
                                      _mm_set1_epi8(ProbabilityBands::kHigh - ProbabilityBands::kMedium)));
    b = _mm_add_epi8(b, _mm_and_si128(edge(ProbabilityBands::kCertainEdge),
                                      _mm_set1_epi8(ProbabilityBands::kCertain - ProbabilityBands::kHigh)));
    const __m128i k = pack16(keep[0], keep[1], keep[2], keep[3]);
    const __m128i old = _mm_loadu_si128(reinterpret_cast<const __m128i*>(dst));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), _mm_or_si128(_mm_and_si128(k, b), _mm_andnot_si128(k, old)));
    return;
  }
#endif
  V4i band[4];
  for (int q = 0; q < 4; ++q)
    band[q] = totalBands4(ns[q], nd[q], all4i(free_value));
  storeBands16(dst, room, band, keep);
}

/*!
 * One object alone on cells [0, n) of a grid row: out = band of 1 - |ns| (1 - p) where
 * p >= min_keep, else unchanged. p and ns are read up to n rounded up to kBlock.
 */
void combineAlone(const float* p, int n, const float* ns, int8_t* out, std::ptrdiff_t room, float min_keep,
                  int8_t free_value)
{
  for (int i = 0; i < n; i += kBlock)
  {
    V4f s[4], nd[4];
    V4i keep[4];
    for (int q = 0; q < 4; ++q)
    {
      const V4f v = load4(p + i + 4 * q);  // <= 1 up to rounding (a total above 1 is band 100 anyway)
      s[q] = load4(ns + i + 4 * q);
      nd[q] = 1.0f - v;
      keep[q] = v >= min_keep;
    }
    if (i + kBlock > n)
      for (int q = 0; q < 4; ++q)
        keep[q] &= (kLane + (i + 4 * q)) < n;
    storeTotalBands16(out + i, room - i, s, nd, keep, free_value);
  }
}

//! Overlapping objects, first pass: nd *= 1 - p on cells [0, n) where p >= min_keep.
void multiplyNotDynamic(const float* p, int n, float* nd, float min_keep)
{
  for (int i = 0; i < n; i += 4)
  {
    const V4f v = min4(load4(p + i), all4(1.0f));
    const V4i keep = (v >= min_keep) & ((kLane + i) < n);
    store4(nd + i, load4(nd + i) * select4(keep, 1.0f - v, all4(1.0f)));
  }
}

//! Overlapping objects, second pass: band of every touched cell (nd != 1) of [0, n), nd reset to 1.
void finishNotDynamic(int n, float* nd, const float* ns, int8_t* out, std::ptrdiff_t room, int8_t free_value)
{
  for (int i = 0; i < n; i += kBlock)
  {
    V4f s[4], d[4];
    V4i touched[4];
    for (int q = 0; q < 4; ++q)
    {
      const int at = i + 4 * q;
      d[q] = load4(nd + at);
      s[q] = load4(ns + at);
      const V4i inside = (kLane + at) < n;
      touched[q] = inside & (d[q] != 1.0f);
      store4(nd + at, select4(inside, all4(1.0f), d[q]));
    }
    storeTotalBands16(out + i, room - i, s, d, touched, free_value);
  }
}

/*!
 * The static layer: ns = 1 - P_s (clamped to [0, 1]; -1 where unknown, NaN) and its Table 1
 * bands, for the blocks of 16 cells whose input differs from `last` (every block when `all`);
 * `last` is updated. ns is padded with 1 up to n + kBlock.
 */
void prepareStatic(const float* ps, size_t n, bool all, float* last, float* ns, int8_t* static_bands,
                   const ProbabilityBands& bands)
{
  const V4i free_value = all4i(bands.quantize(0.0f));
  const V4i every[4] = { all4i(-1), all4i(-1), all4i(-1), all4i(-1) };
  size_t i = 0;
  for (; i + kBlock <= n; i += kBlock)
  {
    if (!all && std::memcmp(ps + i, last + i, kBlock * sizeof(float)) == 0)
      continue;
    std::memcpy(last + i, ps + i, kBlock * sizeof(float));
    V4i band[4];
    for (int q = 0; q < 4; ++q)
    {
      const V4f p = load4(ps + i + 4 * q);
      const V4i unknown = p != p;
      const V4f c = min4(select4(p < 0.0f, all4(0.0f), p), all4(1.0f));
      store4(ns + i + 4 * q, select4(unknown, all4(-1.0f), 1.0f - c));
      band[q] = select4i(unknown, all4i(ProbabilityBands::kUnknown), bands4(c, free_value));
    }
    storeBands16(static_bands + i, kBlock, band, every);
  }
  for (; i < n; ++i)
  {
    const float p = ps[i];
    last[i] = p;
    ns[i] = std::isnan(p) ? -1.0f : 1.0f - std::min(std::max(p, 0.0f), 1.0f);
    static_bands[i] = bands.quantize(p);
  }
  std::fill(ns + n, ns + n + kBlock, 1.0f);
}
