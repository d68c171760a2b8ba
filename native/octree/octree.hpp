// Octree for radius, kNN and random-within-radius neighbour search in 3-D point clouds.
//
// After J. Behley, V. Steinhage, A. B. Cremers, "Efficient Radius Neighbor Search in
// Three-dimensional Point Clouds", ICRA 2015:
//   - points are stored once, reordered so that every octant is a contiguous index range;
//   - octants are split until they hold <= bucket_size points or their extent reaches
//     min_extent;
//   - a radius search (1) skips octants that do not meet the query ball, (2) stops as soon as the
//     ball lies inside the octant just searched, and (3) takes a whole octant without distance
//     tests when the ball contains it.
//
// Distances are Euclidean, in double precision, with the operation order of a plain
// sqrt((qx-px)^2 + (qy-py)^2 + (qz-pz)^2); "within r" means that value is <= r, exactly as a
// brute-force numpy check computes it (the build must not contract to FMA: -ffp-contract=off).
// Every query is independent and draws its random numbers from a generator seeded by
// (seed, query index), so results do not depend on the number of threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dlc_octree {

struct Node {
  double cx, cy, cz;      // centre of the octant's cube
  double extent;          // half the side of the cube
  double lo[3], hi[3];    // tight bounding box of the points inside
  uint32_t start, end;    // index range in the reordered points
  int32_t child[8];       // node index per child code, -1 when empty; all -1 for a leaf
  bool leaf;
};

// A contiguous run of reordered point indices [start, start + count).
struct Range {
  uint32_t start, count;
};

class Octree {
 public:
  // `xyz`: n points, row-major (n, 3) doubles. Copied once, reordered.
  Octree(const double* xyz, std::size_t n, std::size_t bucket_size, double min_extent);

  std::size_t size() const { return n_; }
  std::size_t num_nodes() const { return nodes_.size(); }
  int depth() const { return depth_; }
  const std::vector<uint32_t>& perm() const { return perm_; }  // reordered -> original index
  const std::vector<double>& reordered() const { return pts_; }

  // All points within r of each query: CSR offsets (nq + 1) and original indices, ascending
  // per query when `sorted`.
  // Queries are processed octant by octant (cache friendly): `self_queries` says q are the
  // indexed points in their original order (the order is then free), otherwise every query is
  // located in the tree first. Results never depend on the order or on `threads`.
  void radius(const double* q, std::size_t nq, double r, bool sorted, bool self_queries,
              int threads, std::vector<int64_t>& offsets, std::vector<int64_t>& indices) const;

  // Number of points within r of each query (no index lists are built); `r_each` (nq radii)
  // replaces r when given.
  void count(const double* q, std::size_t nq, double r, bool self_queries, int threads,
             int64_t* out, const double* r_each = nullptr) const;

  // k nearest points of each query within `bound` (infinity: unbounded), ascending distance.
  // Missing entries (fewer than k points within the bound) get distance +inf and index n.
  void knn(const double* q, std::size_t nq, int k, double bound, bool self_queries, int threads,
           double* dist, int64_t* idx) const;

  // For every query and every radius r_j: k_j random distinct points within r_j, in random
  // order; when fewer than k_j exist, all of them in random order repeated cyclically; when
  // none exists, the nearest point. With max_candidates > 0 the draw is among the
  // max_candidates nearest points within the largest radius (the kd-tree backend's
  // semantics), otherwise uniform over the whole ball. out[j] is (nq, k_j) row-major.
  // With `counts` (nq, m) row-major: the number of points inside each ball, capped at
  // count_cap (only as many distance tests as the cap needs).
  void sample(const double* q, std::size_t nq, const std::vector<double>& radii,
              const std::vector<int>& ks, uint64_t seed, int max_candidates, bool self_queries,
              int threads, const std::vector<int64_t*>& out, int64_t* counts = nullptr,
              int64_t count_cap = 0) const;

 private:
  int32_t build(uint32_t start, uint32_t end, double cx, double cy, double cz, double extent,
                int level, std::vector<double>& tmp, std::vector<uint32_t>& tmp_perm);

  bool radius_rec(int32_t node, const double* q, double r, double thr,
                  std::vector<Range>& out) const;
  void multi_rec(int32_t node, const double* qlo, const double* qhi, const double* thr, int lo,
                 int hi, double rmax, std::vector<Range>* sure, std::vector<Range>* maybe,
                 bool* stop) const;
  bool knn_rec(int32_t node, const double* q, std::size_t k, double bound,
               std::vector<std::pair<double, uint32_t>>& heap) const;
  bool ball_inside(const Node& nd, const double* q, double r) const;
  template <class F>
  void for_queries(const double* q, std::size_t nq, bool self_queries, int threads,
                   F&& fn) const;

  std::size_t n_;
  std::size_t bucket_size_;
  double min_extent_;
  int depth_ = 0;
  std::vector<double> pts_;     // reordered xyz, row-major
  std::vector<uint32_t> perm_;  // reordered position -> original index
  std::vector<Node> nodes_;
};

// Largest double t with sqrt(t) <= r: "d2 <= t" is then exactly "sqrt(d2) <= r".
double sq_threshold(double r);

}  // namespace dlc_octree
