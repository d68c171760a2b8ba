// Octree neighbour search (see octree.hpp for the contract).
#include "octree.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <utility>

namespace dlc_octree {

namespace {

constexpr int kMaxDepth = 48;
constexpr std::size_t kChunk = 512;  // queries per work item of the thread pool

inline double dist2(const double* a, const double* b) {
  const double dx = a[0] - b[0];
  const double dy = a[1] - b[1];
  const double dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// Squared distance from the query box [qlo, qhi] (a point q when qlo == qhi == q) to the
// nearest / farthest point of a node's box, with the same operation order as dist2, so that for
// every point p in the node's box min_d2 <= dist2(q, p) <= max_d2 holds exactly in floating
// point (rounding is monotonic).
inline double box_min_d2(const Node& nd, const double* qlo, const double* qhi) {
  double s = 0.0;
  for (int a = 0; a < 3; ++a) {
    double d = 0.0;
    if (qhi[a] < nd.lo[a]) {
      d = nd.lo[a] - qhi[a];
    } else if (qlo[a] > nd.hi[a]) {
      d = qlo[a] - nd.hi[a];
    }
    s = (a == 0) ? d * d : s + d * d;
  }
  return s;
}

inline double box_max_d2(const Node& nd, const double* qlo, const double* qhi) {
  double s = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double d = std::max(std::fabs(qhi[a] - nd.lo[a]), std::fabs(nd.hi[a] - qlo[a]));
    s = (a == 0) ? d * d : s + d * d;
  }
  return s;
}

inline int child_code(const Node& nd, const double* q) {
  return (q[0] > nd.cx ? 1 : 0) | (q[1] > nd.cy ? 2 : 0) | (q[2] > nd.cz ? 4 : 0);
}

inline void push_range(std::vector<Range>& out, uint32_t start, uint32_t count) {
  if (!out.empty() && out.back().start + out.back().count == start) {
    out.back().count += count;
  } else {
    out.push_back({start, count});
  }
}

// splitmix64: a small, fast generator; one independent stream per (seed, query).
struct Rng {
  uint64_t s;
  Rng(uint64_t seed, uint64_t stream) : s(seed ^ (stream * 0xD1B54A32D192ED03ULL)) { next(); }
  uint64_t next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // uniform in [0, n), n < 2^32 (multiply-shift; bias < 2^-32)
  uint32_t below(uint32_t n) { return static_cast<uint32_t>(((next() >> 32) * n) >> 32); }
};

// k positions in [0, total): distinct and in random order when total >= k, otherwise a random
// permutation of [0, total) repeated cyclically.
void draw_positions(Rng& rng, uint32_t total, int k, std::vector<uint32_t>& pos) {
  pos.clear();
  if (total >= static_cast<uint32_t>(k)) {
    // Floyd's algorithm, then a shuffle (Floyd's order is not uniform).
    for (uint32_t j = total - k; j < total; ++j) {
      const uint32_t t = rng.below(j + 1);
      if (std::find(pos.begin(), pos.end(), t) == pos.end()) {
        pos.push_back(t);
      } else {
        pos.push_back(j);
      }
    }
    for (int i = k - 1; i > 0; --i) std::swap(pos[i], pos[rng.below(i + 1)]);
  } else {
    for (uint32_t i = 0; i < total; ++i) pos.push_back(i);
    for (int i = static_cast<int>(total) - 1; i > 0; --i) std::swap(pos[i], pos[rng.below(i + 1)]);
    for (int i = static_cast<int>(total); i < k; ++i) pos.push_back(pos[i % total]);
  }
}

int resolve_threads(int threads) {
  if (threads > 0) return threads;
  const unsigned hc = std::thread::hardware_concurrency();
  return hc == 0 ? 1 : static_cast<int>(hc);
}

}  // namespace

double sq_threshold(double r) {
  if (!(r >= 0.0)) throw std::invalid_argument("radius must be >= 0");
  if (std::isinf(r)) return r;
  double t = r * r;
  while (t > 0.0 && std::sqrt(t) > r) t = std::nextafter(t, 0.0);
  while (std::sqrt(std::nextafter(t, std::numeric_limits<double>::infinity())) <= r) {
    t = std::nextafter(t, std::numeric_limits<double>::infinity());
  }
  return t;
}

Octree::Octree(const double* xyz, std::size_t n, std::size_t bucket_size, double min_extent)
    : n_(n), bucket_size_(std::max<std::size_t>(bucket_size, 1)), min_extent_(min_extent) {
  if (n >= std::numeric_limits<uint32_t>::max()) throw std::invalid_argument("too many points");
  pts_.assign(xyz, xyz + 3 * n);
  perm_.resize(n);
  for (std::size_t i = 0; i < n; ++i) perm_[i] = static_cast<uint32_t>(i);
  for (std::size_t i = 0; i < 3 * n; ++i) {
    if (!std::isfinite(pts_[i])) throw std::invalid_argument("points contain NaN or inf");
  }
  if (n == 0) return;
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) lo[a] = hi[a] = pts_[a];
  for (std::size_t i = 1; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], pts_[3 * i + a]);
      hi[a] = std::max(hi[a], pts_[3 * i + a]);
    }
  }
  double extent = 0.0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, 0.5 * (hi[a] - lo[a]));
  std::vector<double> tmp(3 * n);
  std::vector<uint32_t> tmp_perm(n);
  nodes_.reserve(2 * n / bucket_size_ + 16);
  build(0, static_cast<uint32_t>(n), 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]), extent, 0, tmp, tmp_perm);
}

int32_t Octree::build(uint32_t start, uint32_t end, double cx, double cy, double cz,
                      double extent, int level, std::vector<double>& tmp,
                      std::vector<uint32_t>& tmp_perm) {
  const int32_t id = static_cast<int32_t>(nodes_.size());
  nodes_.emplace_back();
  depth_ = std::max(depth_, level);
  Node nd{};
  nd.cx = cx;
  nd.cy = cy;
  nd.cz = cz;
  nd.extent = extent;
  nd.start = start;
  nd.end = end;
  for (int a = 0; a < 3; ++a) nd.lo[a] = nd.hi[a] = pts_[3 * start + a];
  for (uint32_t i = start + 1; i < end; ++i) {
    for (int a = 0; a < 3; ++a) {
      nd.lo[a] = std::min(nd.lo[a], pts_[3 * i + a]);
      nd.hi[a] = std::max(nd.hi[a], pts_[3 * i + a]);
    }
  }
  for (int c = 0; c < 8; ++c) nd.child[c] = -1;
  const bool degenerate = nd.lo[0] == nd.hi[0] && nd.lo[1] == nd.hi[1] && nd.lo[2] == nd.hi[2];
  nd.leaf = (end - start) <= bucket_size_ || 2.0 * extent <= min_extent_ || extent <= 0.0 ||
            degenerate || level >= kMaxDepth;
  if (nd.leaf) {
    nodes_[id] = nd;
    return id;
  }
  // Counting sort of [start, end) by child code; every child becomes a contiguous range.
  uint32_t counts[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  const double c3[3] = {cx, cy, cz};
  auto code_of = [&](uint32_t i) {
    const double* p = &pts_[3 * i];
    return (p[0] > c3[0] ? 1 : 0) | (p[1] > c3[1] ? 2 : 0) | (p[2] > c3[2] ? 4 : 0);
  };
  for (uint32_t i = start; i < end; ++i) ++counts[code_of(i)];
  uint32_t offs[9];
  offs[0] = start;
  for (int c = 0; c < 8; ++c) offs[c + 1] = offs[c] + counts[c];
  uint32_t fill[8];
  for (int c = 0; c < 8; ++c) fill[c] = offs[c];
  for (uint32_t i = start; i < end; ++i) {
    const uint32_t dst = fill[code_of(i)]++;
    tmp[3 * dst] = pts_[3 * i];
    tmp[3 * dst + 1] = pts_[3 * i + 1];
    tmp[3 * dst + 2] = pts_[3 * i + 2];
    tmp_perm[dst] = perm_[i];
  }
  std::copy(tmp.begin() + 3 * start, tmp.begin() + 3 * end, pts_.begin() + 3 * start);
  std::copy(tmp_perm.begin() + start, tmp_perm.begin() + end, perm_.begin() + start);
  const double h = 0.5 * extent;
  for (int c = 0; c < 8; ++c) {
    if (counts[c] == 0) continue;
    nd.child[c] = build(offs[c], offs[c + 1], cx + ((c & 1) ? h : -h), cy + ((c & 2) ? h : -h),
                        cz + ((c & 4) ? h : -h), h, level + 1, tmp, tmp_perm);
  }
  nodes_[id] = nd;
  return id;
}

// Shortcut 2: is the ball (q, r) inside the octant's cube? Conservative by a relative margin,
// so rounding can only make it answer "no" (which just continues the search).
bool Octree::ball_inside(const Node& nd, const double* q, double r) const {
  const double c[3] = {nd.cx, nd.cy, nd.cz};
  for (int a = 0; a < 3; ++a) {
    const double margin = 1e-9 * (nd.extent + std::fabs(c[a]) + r);
    if (std::fabs(q[a] - c[a]) + r >= nd.extent - margin) return false;
  }
  return true;
}

bool Octree::radius_rec(int32_t node, const double* q, double r, double thr,
                        std::vector<Range>& out) const {
  const Node& nd = nodes_[node];
  if (nd.leaf) {
    for (uint32_t i = nd.start; i < nd.end; ++i) {
      if (dist2(q, &pts_[3 * i]) <= thr) push_range(out, i, 1);
    }
    return ball_inside(nd, q, r);
  }
  const int first = child_code(nd, q);
  for (int t = 0; t < 8; ++t) {
    const int32_t c = nd.child[first ^ t];  // the octant holding q first
    if (c < 0) continue;
    const Node& ch = nodes_[c];
    if (box_min_d2(ch, q, q) > thr) continue;  // shortcut 1: the ball misses the octant
    if (box_max_d2(ch, q, q) <= thr) {         // shortcut 3: the ball holds the whole octant
      push_range(out, ch.start, ch.end - ch.start);
      continue;
    }
    if (radius_rec(c, q, r, thr, out)) return true;  // shortcut 2: ball inside that octant
  }
  return ball_inside(nd, q, r);
}

void Octree::multi_rec(int32_t node, const double* qlo, const double* qhi, const double* thr,
                       int lo, int hi, double rmax, std::vector<Range>* sure,
                       std::vector<Range>* maybe, bool* stop) const {
  // Balls of radii [lo, hi) (ascending thresholds) around every point of the query box
  // [qlo, qhi] (a point: qlo == qhi) meet this octant partially; larger radii took it whole
  // already, smaller ones miss it. No distance tests here: a partial leaf is recorded as
  // "maybe" and its points are tested only when a draw needs them.
  const Node& nd = nodes_[node];
  auto inside = [&](const Node& o) {  // shortcut 2 for every query of the box
    const double c[3] = {o.cx, o.cy, o.cz};
    for (int a = 0; a < 3; ++a) {
      const double margin = 1e-9 * (o.extent + std::fabs(c[a]) + rmax);
      if (qlo[a] - rmax <= c[a] - o.extent + margin) return false;
      if (qhi[a] + rmax >= c[a] + o.extent - margin) return false;
    }
    return true;
  };
  if (nd.leaf) {
    for (int j = lo; j < hi; ++j) push_range(maybe[j], nd.start, nd.end - nd.start);
    *stop = inside(nd);
    return;
  }
  const double mid[3] = {0.5 * (qlo[0] + qhi[0]), 0.5 * (qlo[1] + qhi[1]),
                         0.5 * (qlo[2] + qhi[2])};
  const int first = child_code(nd, mid);
  for (int t = 0; t < 8; ++t) {
    const int32_t c = nd.child[first ^ t];
    if (c < 0) continue;
    const Node& ch = nodes_[c];
    // box-to-box distances with the rounding order of dist2 (exact bounds, see box_min_d2)
    const double mn = box_min_d2(ch, qlo, qhi), mx = box_max_d2(ch, qlo, qhi);
    int a = lo;
    while (a < hi && mn > thr[a]) ++a;  // shortcut 1 for radii [lo, a)
    if (a == hi) continue;
    int b = a;
    while (b < hi && mx > thr[b]) ++b;
    for (int j = b; j < hi; ++j) push_range(sure[j], ch.start, ch.end - ch.start);  // shortcut 3
    if (a < b) {
      multi_rec(c, qlo, qhi, thr, a, b, rmax, sure, maybe, stop);
      if (*stop) return;  // shortcut 2
    }
  }
  *stop = inside(nd);
}

bool Octree::knn_rec(int32_t node, const double* q, std::size_t k, double bound,
                     std::vector<std::pair<double, uint32_t>>& heap) const {
  const Node& nd = nodes_[node];
  if (nd.leaf) {
    for (uint32_t i = nd.start; i < nd.end; ++i) {
      const double d2 = dist2(q, &pts_[3 * i]);
      if (heap.size() < k) {
        if (d2 <= bound) {
          heap.emplace_back(d2, i);
          std::push_heap(heap.begin(), heap.end());
        }
      } else if (d2 < heap.front().first) {
        std::pop_heap(heap.begin(), heap.end());
        heap.back() = {d2, i};
        std::push_heap(heap.begin(), heap.end());
      }
    }
  } else {
    // children by distance of their box, nearest first
    std::pair<double, int32_t> order[8];
    int m = 0;
    for (int c = 0; c < 8; ++c) {
      if (nd.child[c] < 0) continue;
      const double d = box_min_d2(nodes_[nd.child[c]], q, q);
      int j = m++;
      while (j > 0 && order[j - 1].first > d) {
        order[j] = order[j - 1];
        --j;
      }
      order[j] = {d, nd.child[c]};
    }
    for (int j = 0; j < m; ++j) {
      const double worst = heap.size() < k ? bound : heap.front().first;
      if (order[j].first > worst) break;  // shortcut 1 (the rest are farther still)
      if (knn_rec(order[j].second, q, k, bound, heap)) return true;  // shortcut 2
    }
  }
  return heap.size() == k && ball_inside(nd, q, std::sqrt(heap.front().first));
}

template <class F>
void Octree::for_queries(const double* q, std::size_t nq, bool self_queries, int threads,
                         F&& fn) const {
  // fn(query index, thread id). Work is handed out in chunks of an order that visits the
  // queries octant by octant, which keeps the caches warm.
  const int nt = std::max(1, std::min<int>(resolve_threads(threads),
                                           static_cast<int>((nq + kChunk - 1) / kChunk)));
  std::vector<uint32_t> located;
  const uint32_t* order = nullptr;
  if (self_queries && nq == n_) {
    order = perm_.data();
  } else if (nq >= 2 * kChunk && n_ > 0) {
    // node (pre-order id = octree order) holding each query, then a counting sort by it
    std::vector<uint32_t> home(nq);
    std::vector<uint32_t> start(nodes_.size() + 1, 0);
    for (std::size_t i = 0; i < nq; ++i) {
      int32_t node = 0;
      while (!nodes_[node].leaf) {
        const int32_t c = nodes_[node].child[child_code(nodes_[node], q + 3 * i)];
        if (c < 0) break;
        node = c;
      }
      home[i] = static_cast<uint32_t>(node);
      ++start[node + 1];
    }
    for (std::size_t b = 0; b < nodes_.size(); ++b) start[b + 1] += start[b];
    located.resize(nq);
    for (std::size_t i = 0; i < nq; ++i) located[start[home[i]]++] = static_cast<uint32_t>(i);
    order = located.data();
  }
  std::atomic<std::size_t> next{0};
  auto worker = [&](int tid) {
    for (;;) {
      const std::size_t b = next.fetch_add(kChunk);
      if (b >= nq) break;
      const std::size_t e = std::min(nq, b + kChunk);
      for (std::size_t i = b; i < e; ++i) fn(order ? order[i] : i, tid);
    }
  };
  if (nt == 1) {
    worker(0);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(nt - 1);
  for (int t = 1; t < nt; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& th : pool) th.join();
}

void Octree::radius(const double* q, std::size_t nq, double r, bool sorted, bool self_queries,
                    int threads, std::vector<int64_t>& offsets,
                    std::vector<int64_t>& indices) const {
  const double thr = sq_threshold(r);
  const int nt = resolve_threads(threads);
  // per thread: concatenated results and (query, begin, count) records
  std::vector<std::vector<int64_t>> data(nt);
  std::vector<std::vector<std::pair<uint32_t, std::pair<std::size_t, std::size_t>>>> recs(nt);
  std::vector<int64_t> counts(nq, 0);
  std::vector<std::vector<Range>> scratch(nt);
  for_queries(q, nq, self_queries, nt, [&](std::size_t qi, int tid) {
    auto& ranges = scratch[tid];
    ranges.clear();
    if (n_ > 0) radius_rec(0, q + 3 * qi, r, thr, ranges);
    auto& d = data[tid];
    const std::size_t b = d.size();
    for (const Range& rg : ranges) {
      for (uint32_t i = rg.start; i < rg.start + rg.count; ++i) d.push_back(perm_[i]);
    }
    if (sorted) std::sort(d.begin() + b, d.end());
    counts[qi] = static_cast<int64_t>(d.size() - b);
    recs[tid].push_back({static_cast<uint32_t>(qi), {b, d.size() - b}});
  });
  offsets.assign(nq + 1, 0);
  for (std::size_t i = 0; i < nq; ++i) offsets[i + 1] = offsets[i] + counts[i];
  indices.resize(static_cast<std::size_t>(offsets[nq]));
  for (int t = 0; t < nt; ++t) {
    for (const auto& rc : recs[t]) {
      std::copy(data[t].begin() + rc.second.first,
                data[t].begin() + rc.second.first + rc.second.second,
                indices.begin() + offsets[rc.first]);
    }
  }
}

void Octree::count(const double* q, std::size_t nq, double r, bool self_queries, int threads,
                   int64_t* out, const double* r_each) const {
  const double thr = sq_threshold(r);
  const int nt = resolve_threads(threads);
  std::vector<std::vector<Range>> scratch(nt);
  for_queries(q, nq, self_queries, nt, [&](std::size_t qi, int tid) {
    auto& ranges = scratch[tid];
    ranges.clear();
    const double rq = r_each ? r_each[qi] : r;
    if (n_ > 0) radius_rec(0, q + 3 * qi, rq, r_each ? sq_threshold(rq) : thr, ranges);
    int64_t s = 0;
    for (const Range& rg : ranges) s += rg.count;
    out[qi] = s;
  });
}

void Octree::knn(const double* q, std::size_t nq, int k, double bound, bool self_queries,
                 int threads, double* dist, int64_t* idx) const {
  if (k < 1) throw std::invalid_argument("k must be >= 1");
  const double thr = sq_threshold(bound);
  const int nt = resolve_threads(threads);
  std::vector<std::vector<std::pair<double, uint32_t>>> heaps(nt);
  for_queries(q, nq, self_queries, nt, [&](std::size_t qi, int tid) {
    auto& heap = heaps[tid];
    heap.clear();
    if (n_ > 0) knn_rec(0, q + 3 * qi, static_cast<std::size_t>(k), thr, heap);
    std::sort_heap(heap.begin(), heap.end());
    double* dr = dist + qi * k;
    int64_t* ir = idx + qi * k;
    for (std::size_t j = 0; j < static_cast<std::size_t>(k); ++j) {
      if (j < heap.size()) {
        dr[j] = std::sqrt(heap[j].first);
        ir[j] = perm_[heap[j].second];
      } else {
        dr[j] = std::numeric_limits<double>::infinity();
        ir[j] = static_cast<int64_t>(n_);
      }
    }
  });
}

void Octree::sample(const double* q, std::size_t nq, const std::vector<double>& radii,
                    const std::vector<int>& ks, uint64_t seed, int max_candidates,
                    bool self_queries, int threads, const std::vector<int64_t*>& out,
                    int64_t* counts, int64_t count_cap) const {
  const int m = static_cast<int>(radii.size());
  if (m == 0 || ks.size() != radii.size() || out.size() != radii.size()) {
    throw std::invalid_argument("radii, ks and outputs must be non-empty and equally long");
  }
  if (n_ == 0) throw std::invalid_argument("cannot sample neighbours from an empty index");
  // radii in ascending order; `rank[s]` is the position of the caller's radius s
  std::vector<int> rank(m);
  for (int s = 0; s < m; ++s) rank[s] = s;
  std::stable_sort(rank.begin(), rank.end(), [&](int a, int b) { return radii[a] < radii[b]; });
  std::vector<double> thr(m);
  for (int j = 0; j < m; ++j) thr[j] = sq_threshold(radii[rank[j]]);
  const double rmax = radii[rank[m - 1]];
  int kmax = 1;
  for (int s = 0; s < m; ++s) {
    if (ks[s] < 1) throw std::invalid_argument("ks must be >= 1");
    kmax = std::max(kmax, ks[s]);
  }
  // kd-tree-compatible cap: candidates are the `cap` nearest within the largest radius
  const std::size_t cap =
      max_candidates > 0 ? std::min<std::size_t>(std::max(max_candidates, kmax), n_) : 0;
  const int nt = resolve_threads(threads);
  struct Scratch {
    std::vector<std::vector<Range>> sure, maybe;
    std::vector<std::vector<uint32_t>> cum_sm;  // per radius: cumulative counts, sure then maybe
    std::vector<uint32_t> n_sure, n_maybe;
    std::vector<uint32_t> table;                // open-addressing set of drawn positions + 1
    std::vector<Range> exact, tmp;
    std::vector<std::pair<double, uint32_t>> heap;
    std::vector<uint32_t> pos, cum, drawn, accepted;
  };
  std::vector<Scratch> scr(nt);
  std::size_t table_size = 16;
  while (table_size < 2 * static_cast<std::size_t>(8 * kmax + 16)) table_size *= 2;
  for (auto& s : scr) {
    s.sure.resize(m);
    s.maybe.resize(m);
    s.cum_sm.resize(m);
    s.n_sure.resize(m);
    s.n_maybe.resize(m);
    s.table.assign(table_size, 0);
  }
  auto count_of = [](const std::vector<Range>& rs) {
    uint32_t c = 0;
    for (const Range& rg : rs) c += rg.count;
    return c;
  };
  auto classify = [&](const double* qlo, const double* qhi, Scratch& s) {
    for (int j = 0; j < m; ++j) {
      s.sure[j].clear();
      s.maybe[j].clear();
    }
    bool stop = false;
    multi_rec(0, qlo, qhi, thr.data(), 0, m, rmax, s.sure.data(), s.maybe.data(), &stop);
    for (int j = 0; j < m; ++j) {
      auto& cum = s.cum_sm[j];
      cum.clear();
      uint32_t acc = 0;
      for (const Range& rg : s.sure[j]) cum.push_back(acc += rg.count);
      s.n_sure[j] = acc;
      for (const Range& rg : s.maybe[j]) cum.push_back(acc += rg.count);
      s.n_maybe[j] = acc - s.n_sure[j];
    }
  };
  // draw for query qi, given sure (inside every ball j of the query) and maybe ranges
  auto draw = [&](std::size_t qi, const double* qp, Scratch& s) {
    bool have_nearest_cap = false;
    int64_t nearest = -1;
    Rng rng(seed, qi);
    for (int j = 0; j < m; ++j) {
      const int src = rank[j];
      const int k = ks[src];
      int64_t* row = out[src] + qi * static_cast<std::size_t>(k);
      const uint32_t n_sure = s.n_sure[j];
      const uint32_t n_maybe = s.n_maybe[j];
      if (counts) {  // points inside ball j, capped: test maybe points only while needed
        int64_t c = n_sure;
        for (std::size_t g = 0; g < s.maybe[j].size() && c < count_cap; ++g) {
          const Range& rg = s.maybe[j][g];
          for (uint32_t i = rg.start; i < rg.start + rg.count && c < count_cap; ++i) {
            if (dist2(qp, &pts_[3 * i]) <= thr[j]) ++c;
          }
        }
        counts[qi * m + src] = std::min(c, count_cap);
      }
      // kd-tree-compatible cap: a ball holding more than `cap` points is sampled among its
      // `cap` nearest (and so is every larger ball); a ball with fewer lies wholly among them.
      bool capped = cap > 0 && n_sure > cap;
      const bool ambiguous = cap > 0 && !capped && n_sure + n_maybe > cap;
      if (!capped && !ambiguous && n_sure + n_maybe >= static_cast<uint32_t>(4 * k)) {
        // Rejection sampling without replacement over sure + maybe points: only the drawn
        // "maybe" points get a distance test. The accepted sequence is a uniform random
        // ordered k-subset of the ball (ball points are exchangeable under the draw).
        const uint32_t total = n_sure + n_maybe;
        const auto& cum = s.cum_sm[j];
        const std::size_t n_sure_ranges = s.sure[j].size();
        const std::size_t mask = s.table.size() - 1;
        s.drawn.clear();
        s.accepted.clear();
        const int limit = 8 * k + 16;
        for (int attempt = 0; attempt < limit && static_cast<int>(s.accepted.size()) < k;
             ++attempt) {
          const uint32_t p = rng.below(total);
          std::size_t h = (p * 0x9E3779B1u) & mask;  // drawn before? (set of p + 1)
          while (s.table[h] != 0 && s.table[h] != p + 1) h = (h + 1) & mask;
          if (s.table[h] != 0) continue;
          s.table[h] = p + 1;
          s.drawn.push_back(static_cast<uint32_t>(h));
          const std::size_t g = std::upper_bound(cum.begin(), cum.end(), p) - cum.begin();
          const Range& rg = g < n_sure_ranges ? s.sure[j][g] : s.maybe[j][g - n_sure_ranges];
          const uint32_t i = rg.start + (p - (cum[g] - rg.count));
          if (p < n_sure || dist2(qp, &pts_[3 * i]) <= thr[j]) s.accepted.push_back(i);
        }
        for (uint32_t h : s.drawn) s.table[h] = 0;
        if (static_cast<int>(s.accepted.size()) == k) {
          for (int c = 0; c < k; ++c) row[c] = perm_[s.accepted[c]];
          continue;
        }
        // too many rejections: an exact draw below (fresh, so still uniform)
      }
      // exact ball: sure ranges + the maybe points that pass the distance test (not needed
      // when the sure part alone exceeds the cap)
      s.exact.assign(s.sure[j].begin(), s.sure[j].end());
      uint32_t total = n_sure + n_maybe / 2;  // estimate, for the capped case
      if (!capped) {
        for (const Range& rg : s.maybe[j]) {
          for (uint32_t i = rg.start; i < rg.start + rg.count; ++i) {
            if (dist2(qp, &pts_[3 * i]) <= thr[j]) push_range(s.exact, i, 1);
          }
        }
        total = count_of(s.exact);
        capped = cap > 0 && total > cap;
      }
      if (capped && !have_nearest_cap) {
        // The `cap` nearest lie in any ball around q that holds >= cap points: take the
        // ball of radius j, or a smaller one whose radius is interpolated from the counts
        // (T(r) ~ r^alpha between the previous radius and this one) when it holds enough,
        // then the `cap` smallest distances by a partial sort: O(cap).
        const std::vector<Range>* src_ranges = &s.exact;
        const uint32_t prev = j > 0 ? count_of(s.sure[j - 1]) : 0;
        if (total > 2 * cap) {
          const double r_hi = radii[rank[j]];
          const double r_lo = j > 0 ? radii[rank[j - 1]] : 0.0;
          double r_mid;
          if (prev >= 8 && r_lo > 0.0) {
            const double alpha = std::log(double(total) / prev) / std::log(r_hi / r_lo);
            r_mid = r_lo * std::pow(1.25 * cap / prev, 1.0 / std::max(alpha, 0.5));
          } else {
            r_mid = r_hi * std::sqrt(1.25 * cap / total);  // surfaces: T ~ r^2
          }
          if (r_mid > r_lo && r_mid < r_hi) {
            s.tmp.clear();
            radius_rec(0, qp, r_mid, sq_threshold(r_mid), s.tmp);
            if (count_of(s.tmp) >= cap) src_ranges = &s.tmp;
          }
        }
        s.heap.clear();
        auto gather = [&](const std::vector<Range>& rs) {
          for (const Range& rg : rs) {
            for (uint32_t i = rg.start; i < rg.start + rg.count; ++i) {
              s.heap.emplace_back(dist2(qp, &pts_[3 * i]), i);
            }
          }
        };
        gather(*src_ranges);
        if (src_ranges == &s.exact && n_sure > cap) {
          // ball j unresolved: its sure part already holds > cap points inside the ball, so
          // the cap nearest of sure + maybe are the cap nearest of the ball
          gather(s.maybe[j]);
        }
        std::nth_element(s.heap.begin(), s.heap.begin() + (cap - 1), s.heap.end());
        s.heap.resize(cap);
        have_nearest_cap = true;
      }
      if (capped) total = static_cast<uint32_t>(cap);
      if (total == 0) {  // empty ball: the nearest point
        if (nearest < 0) {
          double d;
          knn(qp, 1, 1, std::numeric_limits<double>::infinity(), false, 1, &d, &nearest);
        }
        for (int c = 0; c < k; ++c) row[c] = nearest;
        continue;
      }
      draw_positions(rng, total, k, s.pos);
      if (capped) {
        for (int c = 0; c < k; ++c) row[c] = perm_[s.heap[s.pos[c]].second];
        continue;
      }
      const auto& rs = s.exact;
      s.cum.resize(rs.size());
      uint32_t acc = 0;
      for (std::size_t g = 0; g < rs.size(); ++g) {
        acc += rs[g].count;
        s.cum[g] = acc;  // exclusive end of range g in position space
      }
      for (int c = 0; c < k; ++c) {
        const uint32_t p = s.pos[c];
        const std::size_t g = std::upper_bound(s.cum.begin(), s.cum.end(), p) - s.cum.begin();
        const uint32_t before = s.cum[g] - rs[g].count;
        row[c] = perm_[rs[g].start + (p - before)];
      }
    }
  };
  if (self_queries && nq == n_) {
    // The queries are the indexed points: one classification per leaf octant, for the box
    // of its points, shared by all of them (sure: inside every query's ball).
    std::vector<int32_t> leaves;
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      if (nodes_[i].leaf) leaves.push_back(static_cast<int32_t>(i));
    }
    const std::size_t per_item = std::max<std::size_t>(1, kChunk / bucket_size_);
    const int nt_eff = std::max(1, std::min<int>(nt, static_cast<int>(leaves.size() / per_item)));
    std::atomic<std::size_t> next{0};
    auto worker = [&](int tid) {
      Scratch& s = scr[tid];
      for (;;) {
        const std::size_t b = next.fetch_add(per_item);
        if (b >= leaves.size()) break;
        const std::size_t e = std::min(leaves.size(), b + per_item);
        for (std::size_t l = b; l < e; ++l) {
          const Node& leaf = nodes_[leaves[l]];
          classify(leaf.lo, leaf.hi, s);
          for (uint32_t p = leaf.start; p < leaf.end; ++p) {
            const std::size_t qi = perm_[p];
            draw(qi, q + 3 * qi, s);
          }
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < nt_eff; ++t) pool.emplace_back(worker, t);
    worker(0);
    for (auto& th : pool) th.join();
    return;
  }
  for_queries(q, nq, self_queries, nt, [&](std::size_t qi, int tid) {
    Scratch& s = scr[tid];
    const double* qp = q + 3 * qi;
    classify(qp, qp, s);
    draw(qi, qp, s);
  });
}

}  // namespace dlc_octree
