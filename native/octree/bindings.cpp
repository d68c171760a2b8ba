// nanobind bindings of the octree: zero-copy numpy in, numpy arrays owned by capsules out.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "octree.hpp"

namespace nb = nanobind;
using dlc_octree::Octree;

using Points = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;

namespace {

template <class T>
nb::ndarray<nb::numpy, T> to_numpy(std::vector<T>&& v, std::vector<std::size_t> shape) {
  auto* heap = new std::vector<T>(std::move(v));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T>(heap->data(), shape.size(), shape.data(), owner);
}

void check_finite(const Points& q) {
  const double* d = q.data();
  const std::size_t n = 3 * q.shape(0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(d[i])) {
      throw nb::value_error(
          ("query " + std::to_string(i / 3) + " has a NaN or inf coordinate").c_str());
    }
  }
}

// Points within r of every query (within radii[i] of query i when radii is given), int64 (Q,).
nb::ndarray<nb::numpy, int64_t> counts(const Octree& t, const Points& q, double r,
                                       const double* radii, bool self_queries, int threads) {
  std::vector<int64_t> out(q.shape(0));
  {
    nb::gil_scoped_release nogil;
    t.count(q.data(), q.shape(0), r, self_queries, threads, out.data(), radii);
  }
  const std::size_t n = out.size();
  return to_numpy(std::move(out), {n});
}

}  // namespace

NB_MODULE(_octree, m) {
  m.doc() = "Octree neighbour search (Behley et al. 2015) with radius, kNN and sampling queries.";

  nb::class_<Octree>(m, "Octree")
      .def(
          "__init__",
          [](Octree* self, Points pts, std::size_t bucket_size, double min_extent) {
            nb::gil_scoped_release nogil;
            new (self) Octree(pts.data(), pts.shape(0), bucket_size, min_extent);
          },
          nb::arg("points"), nb::arg("bucket_size") = 16, nb::arg("min_extent") = 0.0,
          "Build over float64 (N, 3) points (copied once, reordered octant by octant).")
      .def_prop_ro("size", &Octree::size)
      .def_prop_ro("num_nodes", &Octree::num_nodes)
      .def_prop_ro("depth", &Octree::depth)
      .def(
          "perm",
          [](const Octree& t) {
            std::vector<int64_t> p(t.perm().begin(), t.perm().end());
            return to_numpy(std::move(p), {p.size()});
          },
          "Original index of every reordered position (octree order).")
      .def(
          "radius",
          [](const Octree& t, Points q, double r, bool sorted, bool self_queries, int threads) {
            check_finite(q);
            if (!(r >= 0.0)) throw nb::value_error("radius must be >= 0");
            std::vector<int64_t> off, idx;
            {
              nb::gil_scoped_release nogil;
              t.radius(q.data(), q.shape(0), r, sorted, self_queries, threads, off, idx);
            }
            const std::size_t no = off.size(), ni = idx.size();
            return nb::make_tuple(to_numpy(std::move(off), {no}), to_numpy(std::move(idx), {ni}));
          },
          nb::arg("queries"), nb::arg("r"), nb::arg("sorted") = true,
          nb::arg("self_queries") = false, nb::arg("threads") = 0,
          "All points within r: CSR (offsets int64 (Q+1,), indices int64).")
      .def(
          "count",
          [](const Octree& t, Points q, double r, bool self_queries, int threads) {
            check_finite(q);
            if (!(r >= 0.0)) throw nb::value_error("radius must be >= 0");
            return counts(t, q, r, nullptr, self_queries, threads);
          },
          nb::arg("queries"), nb::arg("r"), nb::arg("self_queries") = false,
          nb::arg("threads") = 0, "Number of points within r of every query, int64 (Q,).")
      .def(
          "count_each",
          [](const Octree& t, Points q, nb::ndarray<const double, nb::ndim<1>, nb::c_contig,
                                                   nb::device::cpu> r, bool self_queries,
             int threads) {
            check_finite(q);
            if (r.shape(0) != q.shape(0)) throw nb::value_error("need one radius per query");
            for (std::size_t i = 0; i < r.shape(0); ++i) {
              if (!(r.data()[i] >= 0.0)) throw nb::value_error("radii must be >= 0");
            }
            return counts(t, q, 0.0, r.data(), self_queries, threads);
          },
          nb::arg("queries"), nb::arg("radii"), nb::arg("self_queries") = false,
          nb::arg("threads") = 0, "Number of points within radii[i] of query i, int64 (Q,).")
      .def(
          "knn",
          [](const Octree& t, Points q, int k, double bound, bool self_queries, int threads) {
            check_finite(q);
            if (k < 1) throw nb::value_error("k must be >= 1");
            if (!(bound >= 0.0)) throw nb::value_error("bound must be >= 0");
            const std::size_t nq = q.shape(0);
            std::vector<double> d(nq * k);
            std::vector<int64_t> i(nq * k);
            {
              nb::gil_scoped_release nogil;
              t.knn(q.data(), nq, k, bound, self_queries, threads, d.data(), i.data());
            }
            const std::size_t kk = static_cast<std::size_t>(k);
            return nb::make_tuple(to_numpy(std::move(d), {nq, kk}),
                                  to_numpy(std::move(i), {nq, kk}));
          },
          nb::arg("queries"), nb::arg("k"), nb::arg("bound") = INFINITY,
          nb::arg("self_queries") = false, nb::arg("threads") = 0,
          "k nearest within bound: distances (inf when missing) and indices (N when missing).")
      .def(
          "sample",
          [](const Octree& t, Points q, std::vector<double> radii, std::vector<int> ks,
             uint64_t seed, int max_candidates, bool self_queries, int threads,
             int64_t count_cap) -> nb::object {
            check_finite(q);
            if (radii.empty() || radii.size() != ks.size()) {
              throw nb::value_error("radii and ks must be non-empty and equally long");
            }
            for (double r : radii) {
              if (!(r >= 0.0)) throw nb::value_error("radii must be >= 0");
            }
            for (int k : ks) {
              if (k < 1) throw nb::value_error("ks must be >= 1");
            }
            if (t.size() == 0) throw nb::value_error("cannot sample neighbours from an empty index");
            const std::size_t nq = q.shape(0);
            std::vector<std::vector<int64_t>> bufs(ks.size());
            std::vector<int64_t*> outs;
            for (std::size_t s = 0; s < ks.size(); ++s) {
              bufs[s].resize(nq * ks[s]);
              outs.push_back(bufs[s].data());
            }
            std::vector<int64_t> cnt(count_cap > 0 ? nq * radii.size() : 0);
            {
              nb::gil_scoped_release nogil;
              t.sample(q.data(), nq, radii, ks, seed, max_candidates, self_queries, threads,
                       outs, count_cap > 0 ? cnt.data() : nullptr, count_cap);
            }
            nb::list res;
            for (std::size_t s = 0; s < ks.size(); ++s) {
              res.append(to_numpy(std::move(bufs[s]), {nq, static_cast<std::size_t>(ks[s])}));
            }
            if (count_cap <= 0) return res;
            const std::size_t m = radii.size();
            return nb::make_tuple(res, to_numpy(std::move(cnt), {nq, m}));
          },
          nb::arg("queries"), nb::arg("radii"), nb::arg("ks"), nb::arg("seed"),
          nb::arg("max_candidates") = 0, nb::arg("self_queries") = false,
          nb::arg("threads") = 0, nb::arg("count_cap") = 0,
          "k_j random neighbours within r_j per query (list of int64 (Q, k_j)); "
          "max_candidates > 0 restricts the draw to that many nearest points; count_cap > 0 "
          "also returns the points inside each ball, capped, int64 (Q, len(radii)).");
}
