// lsproj for Python (pybind11): numpy arrays in and out of the one-call operations, the file jobs,
// and the readers and writers. Every computation runs with the GIL released on a worker thread
// while the calling thread watches for signals: Ctrl-C sets the run's cancel flag and raises
// KeyboardInterrupt once the work has stopped (between blocks of queries or chunks).
#include "ops/jobs/context.hpp"
#include "ops/param_options.hpp"

#include <lsproj/lsproj.hpp>

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <future>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

namespace py = pybind11;
using namespace lsproj;

namespace {

// ---- arguments -----------------------------------------------------------------------------

// An (N, 3) array's points for one call: float64 in C order is read where it lies (`array` keeps it
// alive while `view` reads it); float32 and other layouts are converted once, into `owned`. Moving
// one keeps its view valid (the columns' buffers move with it).
struct Points {
  py::array array;
  Cloud owned;
  CloudView view;
  std::size_t size() const { return view.size(); }
};

// ValueError naming `what` and the first row that is not finite; TypeError for what is not an array.
Points points_of(const py::handle& obj, const char* what) {
  if (!py::isinstance<py::array>(obj))
    throw py::type_error(std::string(what) + " must be a numpy array of shape (N, 3)");
  const auto a = py::reinterpret_borrow<py::array>(obj);
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(std::string(what) + " must have shape (N, 3), not " +
                          std::string(py::str(obj.attr("shape"))));
  const char kind = a.dtype().kind();
  if (kind != 'f' || (a.itemsize() != 8 && a.itemsize() != 4))
    throw py::value_error(std::string(what) + " must be float64 or float32, not " +
                          std::string(py::str(a.dtype())));
  Points p;
  const auto n = static_cast<std::size_t>(a.shape(0));
  if (py::isinstance<py::array_t<double, py::array::c_style>>(a)) {
    p.array = a;
    p.view = CloudView::interleaved(static_cast<const double*>(a.data()), n);
  } else {
    const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    const auto v = d.unchecked<2>();
    p.owned.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto r = static_cast<py::ssize_t>(i);
      p.owned.x[i] = v(r, 0);
      p.owned.y[i] = v(r, 1);
      p.owned.z[i] = v(r, 2);
    }
    p.view = p.owned.view();
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double x = p.view.x[i], y = p.view.y[i], z = p.view.z[i];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      throw py::value_error(std::string(what) + " row " + std::to_string(i) + " is not finite (" +
                            std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z) + ")");
  }
  return p;
}

// The points as a Cloud of their own, for the calls that take one.
Cloud cloud_of(const py::handle& obj, const char* what) {
  Points p = points_of(obj, what);
  if (!p.owned.empty()) return std::move(p.owned);
  Cloud c;
  c.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    c.x[i] = p.view.x[i];
    c.y[i] = p.view.y[i];
    c.z[i] = p.view.z[i];
  }
  return c;
}

py::array_t<double> array_of(const Cloud& c) {
  py::array_t<double> out({static_cast<py::ssize_t>(c.size()), py::ssize_t{3}});
  auto o = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < c.size(); ++i) {
    o(i, 0) = c.x[i];
    o(i, 1) = c.y[i];
    o(i, 2) = c.z[i];
  }
  return out;
}

py::array_t<double> array_of(const std::vector<Vec3>& v) {
  py::array_t<double> out({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto o = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) o(i, k) = v[i][k];
  return out;
}

template <class T>
T cast_param(const py::handle& v, const std::string& name, const char* expected) {
  try {
    return v.cast<T>();
  } catch (const py::cast_error&) {
    throw py::type_error(name + " expects " + expected + ", not " +
                         std::string(py::str(py::type::of(v).attr("__name__"))));
  }
}

// The projection parameters from keyword arguments named as the CLI's options (min_support for
// --min-support); TypeError for an unknown keyword, ValueError for a value out of range.
Params params_of(const py::kwargs& kw, const char* function) {
  ParamOptions o;
  for (const auto& [key, value] : kw) {
    const std::string name = py::str(key);
    if (value.is_none()) continue;
    if (name == "fit") {
      o.fit = cast_param<std::string>(value, name, "a str");
    } else if (name == "scale") {
      if (py::isinstance<py::str>(value))
        o.scale = value.cast<std::string>();
      else
        o.scale =
            py::str(py::float_(cast_param<double>(value, name, "a number or 'auto'")).attr("__repr__")());
    } else if (name == "scale_factor") {
      o.scale_factor = cast_param<double>(value, name, "a number");
    } else if (name == "eps") {
      o.eps = cast_param<double>(value, name, "a number");
    } else if (name == "max_iters") {
      o.max_iters = cast_param<int>(value, name, "an int");
    } else if (name == "min_support") {
      const long long m = cast_param<long long>(value, name, "an int");
      if (m < 0) throw py::value_error("min_support expects a non-negative integer");
      o.min_support = static_cast<std::size_t>(m);
    } else if (name == "fit_scales") {
      o.fit_scales = cast_param<int>(value, name, "an int");
    } else if (name == "normal_weights") {
      if (py::isinstance<py::bool_>(value))
        o.normal_weights = value.cast<bool>() ? "on" : "off";
      else
        o.normal_weights = cast_param<std::string>(value, name, "a bool or 'on'/'off'");
    } else if (name == "preset") {
      o.preset = cast_param<std::string>(value, name, "a str");
    } else {
      throw py::type_error(std::string(function) + "() got an unexpected keyword argument '" + name + "'");
    }
  }
  try {
    return o.params(Spelling::python);
  } catch (const UsageError& e) {
    throw py::value_error(e.what());
  }
}

std::optional<std::size_t> memory_of(const py::object& memory) {
  if (memory.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(memory)) {
    const std::string text = memory.cast<std::string>();
    const std::size_t bytes = parse_memory_size(text);
    if (bytes == 0)
      throw py::value_error("memory expects a size such as '4G' or '512M', or bytes, got '" + text + "'");
    return bytes;
  }
  const long long bytes = cast_param<long long>(memory, "memory", "bytes (an int) or a size such as '4G'");
  if (bytes <= 0) throw py::value_error("memory expects a positive number of bytes");
  return static_cast<std::size_t>(bytes);
}

JobOptions job_of(const std::optional<int>& threads) {
  if (threads && *threads < 1)
    throw py::value_error("threads expects an integer >= 1 (None: OMP_NUM_THREADS, else every core)");
  JobOptions job;
  job.threads = threads;
  return job;
}

// DP's direction (x, y, z), finite and non-zero; nullopt: PointLSP.
std::optional<Vec3> direction_of(const std::optional<std::vector<double>>& v) {
  if (!v) return std::nullopt;
  if (v->size() != 3) throw py::value_error("direction expects three numbers (x, y, z)");
  const Vec3 d((*v)[0], (*v)[1], (*v)[2]);
  if (!(d.norm() > 0) || !d.allFinite()) throw py::value_error("direction must be finite and non-zero");
  return d;
}

void require_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    PyErr_SetObject(PyExc_FileNotFoundError,
                    py::make_tuple(2, "No such file or directory", path).ptr());  // errno.ENOENT
    throw py::error_already_set();
  }
}

// ---- running with the GIL released ---------------------------------------------------------

// Runs work(cancel) on a worker thread with the GIL released; the calling thread checks for signals
// every 50 ms. On a signal's exception (KeyboardInterrupt) it sets the cancel flag, waits for the
// work to stop and raises that exception; otherwise the work's result or its exception.
template <class F>
auto run_released(F&& work) -> decltype(work(std::declval<const std::atomic<bool>*>())) {
  using R = decltype(work(std::declval<const std::atomic<bool>*>()));
  std::atomic<bool> cancel{false};
  std::packaged_task<R()> task([&] { return work(&cancel); });
  auto result = task.get_future();
  std::thread worker;
  {
    py::gil_scoped_release release;
    worker = std::thread(std::move(task));
  }
  bool interrupted = false;
  for (;;) {
    {
      py::gil_scoped_release release;
      if (result.wait_for(std::chrono::milliseconds(50)) == std::future_status::ready) break;
    }
    if (PyErr_CheckSignals() != 0) {
      interrupted = true;
      cancel = true;
      py::gil_scoped_release release;
      result.wait();
      break;
    }
  }
  {
    py::gil_scoped_release release;
    worker.join();
  }
  if (interrupted) {
    try {
      result.get();
    } catch (...) {  // Cancelled, or whatever stopped it first: the signal's exception wins
    }
    throw py::error_already_set();
  }
  return result.get();
}

// A Python callable called from the worker: with the GIL, and its first exception kept and the run
// cancelled, to be raised once the run has stopped.
struct Callback {
  py::object fn;
  std::exception_ptr error;
  std::atomic<bool>* cancel = nullptr;
  void operator()(const std::string& stage, std::size_t done, std::size_t total) {
    if (error) return;
    py::gil_scoped_acquire gil;
    try {
      fn(stage, done, total);
    } catch (...) {
      error = std::current_exception();
      if (cancel) *cancel = true;
    }
  }
};

// ---- the operations ------------------------------------------------------------------------

// A cloud and its index, built once for many projections.
struct PyIndex {
  Cloud cloud;
  Index index;
};

std::shared_ptr<PyIndex> make_index(const py::handle& xyz, std::optional<int> threads) {
  auto out = std::make_shared<PyIndex>();
  out->cloud = cloud_of(xyz, "xyz");
  if (out->cloud.empty()) throw py::value_error("xyz holds no points");
  const JobOptions job = job_of(threads);
  run_released([&](const std::atomic<bool>*) {
    const JobContext context(job);
    out->index = Index(out->cloud, context.run());
    return 0;
  });
  return out;
}

py::array_t<double> py_thin(const py::handle& xyz, std::optional<int> threads, const py::kwargs& kw) {
  const Params params = params_of(kw, "thin");
  const Points points = points_of(xyz, "xyz");
  if (points.size() == 0) throw py::value_error("xyz holds no points");
  JobOptions job = job_of(threads);
  Cloud moved;
  run_released([&](const std::atomic<bool>* cancel) {
    job.cancel = cancel;
    const JobContext context(job);
    lsproj::thin(points.view, moved, params, context.run());
    return 0;
  });
  return array_of(moved);
}

py::object py_project(const py::handle& cloud_or_index, const py::handle& queries_array,
                      std::optional<std::vector<double>> direction, bool info, std::optional<int> threads,
                      const py::kwargs& kw) {
  const Params params = params_of(kw, "project");
  std::shared_ptr<PyIndex> given;
  if (py::isinstance<PyIndex>(cloud_or_index)) given = cloud_or_index.cast<std::shared_ptr<PyIndex>>();
  Points own;
  if (!given) {
    own = points_of(cloud_or_index, "cloud");
    if (own.size() == 0) throw py::value_error("cloud holds no points");
  }
  const CloudView cloud = given ? given->cloud.view() : own.view;
  const Points queries_points = points_of(queries_array, "queries");
  const CloudView& queries = queries_points.view;
  const std::optional<Vec3> d = direction_of(direction);
  JobOptions job = job_of(threads);
  const auto results = run_released([&](const std::atomic<bool>* cancel) {
    job.cancel = cancel;
    const JobContext context(job);
    const RunOptions& run = context.run();
    const Index* index = given ? &given->index : nullptr;
    return d ? lsproj::project_along(cloud, queries, *d, params, run, index)
             : lsproj::project(cloud, queries, params, run, index);
  });
  const auto m = static_cast<py::ssize_t>(results.size());
  py::array_t<double> points({m, py::ssize_t{3}}), normal({m, py::ssize_t{3}});
  py::array_t<double> t(m);
  py::array_t<std::uint32_t> iterations(m), support(m);
  py::array_t<std::uint8_t> stop(m);
  auto p = points.mutable_unchecked<2>();
  auto n = normal.mutable_unchecked<2>();
  auto tt = t.mutable_unchecked<1>();
  auto it = iterations.mutable_unchecked<1>();
  auto su = support.mutable_unchecked<1>();
  auto st = stop.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < m; ++i) {
    const Projection& r = results[i];
    for (int k = 0; k < 3; ++k) {
      p(i, k) = r.point[k];
      n(i, k) = r.direction[k];
    }
    tt(i) = r.t;
    it(i) = r.iterations;
    su(i) = static_cast<std::uint32_t>(r.support);
    st(i) = static_cast<std::uint8_t>(r.stop);
  }
  if (!info) return points;
  py::dict extra;
  extra["normal"] = normal;
  extra["t"] = t;
  extra["iterations"] = iterations;
  extra["support"] = support;
  extra["stop"] = stop;
  return py::make_tuple(points, extra);
}

py::array_t<double> py_normals(const py::handle& xyz, const std::string& method, const std::string& orient,
                               std::size_t neighbours, std::optional<int> threads, const py::kwargs& kw) {
  const Params params = params_of(kw, "normals");
  NormalOptions o;
  if (method == "projection")
    o.method = NormalMethod::projection;
  else if (method == "pca")
    o.method = NormalMethod::pca;
  else if (method != "fit")
    throw py::value_error("unknown method '" + method + "' (known: fit, pca, projection)");
  if (orient == "none")
    o.orient = Orientation::none;
  else if (orient != "mst")
    throw py::value_error("unknown orient '" + orient + "' (known: mst, none)");
  if (neighbours < 2 || neighbours > 1000)
    throw py::value_error("neighbours expects an integer in [2, 1000]");
  o.neighbours = neighbours;
  const Points points = points_of(xyz, "xyz");
  if (points.size() == 0) throw py::value_error("xyz holds no points");
  JobOptions job = job_of(threads);
  const auto result = run_released([&](const std::atomic<bool>* cancel) {
    job.cancel = cancel;
    const JobContext context(job);
    return lsproj::normals(points.view, params, o, context.run());
  });
  return array_of(result);
}

// ---- files ---------------------------------------------------------------------------------

// A file's encoding as read, carried by the attributes so that writing them back keeps it.
struct PyLayout {
  std::shared_ptr<const FileLayout> layout;
};

py::dtype dtype_of(ScalarType t) {
  switch (t) {
    case ScalarType::i8:
      return py::dtype::of<std::int8_t>();
    case ScalarType::u8:
      return py::dtype::of<std::uint8_t>();
    case ScalarType::i16:
      return py::dtype::of<std::int16_t>();
    case ScalarType::u16:
      return py::dtype::of<std::uint16_t>();
    case ScalarType::i32:
      return py::dtype::of<std::int32_t>();
    case ScalarType::u32:
      return py::dtype::of<std::uint32_t>();
    case ScalarType::i64:
      return py::dtype::of<std::int64_t>();
    case ScalarType::u64:
      return py::dtype::of<std::uint64_t>();
    case ScalarType::f32:
      return py::dtype::of<float>();
    default:
      return py::dtype::of<double>();
  }
}

std::optional<ScalarType> scalar_of(const py::dtype& d) {
  const char kind = d.kind();
  const auto size = d.itemsize();
  if (kind == 'b' && size == 1) return ScalarType::u8;
  if (kind == 'i')
    return size == 1   ? ScalarType::i8
           : size == 2 ? ScalarType::i16
           : size == 4 ? ScalarType::i32
                       : ScalarType::i64;
  if (kind == 'u')
    return size == 1   ? ScalarType::u8
           : size == 2 ? ScalarType::u16
           : size == 4 ? ScalarType::u32
                       : ScalarType::u64;
  if (kind == 'f' && size == 4) return ScalarType::f32;
  if (kind == 'f' && size == 8) return ScalarType::f64;
  return std::nullopt;
}

// A B-spline surface as a dict of numpy arrays: the keys of the surface command's patch file.
py::dict surface_dict(const BSplineSurface& s) {
  py::dict d;
  d["degree_u"] = s.degree_u;
  d["degree_v"] = s.degree_v;
  d["knots_u"] = py::array_t<double>(static_cast<py::ssize_t>(s.knots_u.size()), s.knots_u.data());
  d["knots_v"] = py::array_t<double>(static_cast<py::ssize_t>(s.knots_v.size()), s.knots_v.data());
  py::array_t<double> c(
      {static_cast<py::ssize_t>(s.count_u), static_cast<py::ssize_t>(s.count_v), py::ssize_t{3}});
  auto w = c.mutable_unchecked<3>();
  for (std::size_t i = 0; i < s.count_u; ++i)
    for (std::size_t j = 0; j < s.count_v; ++j)
      for (int k = 0; k < 3; ++k)
        w(static_cast<py::ssize_t>(i), static_cast<py::ssize_t>(j), k) = s.pole(i, j)[k];
  d["control_points"] = c;
  return d;
}

py::dict py_fit_surface(const py::handle& xyz, const py::handle& boundary_array,
                        std::optional<std::vector<std::size_t>> corners, int degree,
                        std::optional<std::pair<std::size_t, std::size_t>> control, double smoothing,
                        double max_distance, int corrections, std::optional<int> threads,
                        const py::kwargs& kw) {
  const Params params = params_of(kw, "fit_surface");
  const Points points = points_of(xyz, "xyz");
  if (points.size() == 0) throw py::value_error("xyz holds no points");
  const CloudView& cloud = points.view;
  const Cloud outline = cloud_of(boundary_array, "boundary");
  std::vector<Vec3> boundary;
  for (std::size_t i = 0; i < outline.size(); ++i) boundary.push_back(outline.point(i));
  SurfaceOptions o;
  if (corners) o.corners = *corners;
  o.degree = degree;
  if (control) std::tie(o.control_u, o.control_v) = *control;
  o.smoothing = smoothing;
  o.max_distance = max_distance;
  o.corrections = corrections;
  JobOptions job = job_of(threads);
  const SurfaceResult r = run_released([&](const std::atomic<bool>* cancel) {
    job.cancel = cancel;
    const JobContext context(job);
    return lsproj::fit_surface(cloud, boundary, params, o, context.run());
  });
  py::dict d = surface_dict(r.surface);
  const SurfaceFitReport& f = r.report;
  py::dict report;
  report["rms"] = f.rms;
  report["max"] = f.max;
  report["points_used"] = f.points_used;
  report["points_outside"] = f.points_outside;
  report["points_far"] = f.points_far;
  report["iterations"] = f.iterations;
  report["converged"] = f.converged;
  report["corrections"] = f.corrections;
  report["fold_overs"] = f.fold_overs;
  report["corners"] = py::make_tuple(r.corners[0], r.corners[1], r.corners[2], r.corners[3]);
  d["report"] = report;
  const auto n = static_cast<py::ssize_t>(r.used.size());
  py::array_t<std::uint64_t> used(n);
  for (py::ssize_t k = 0; k < n; ++k) used.mutable_at(k) = r.used[static_cast<std::size_t>(k)];
  d["used"] = used;
  d["u"] = py::array_t<double>(n, r.u.data());
  d["v"] = py::array_t<double>(n, r.v.data());
  d["distance"] = py::array_t<double>(n, r.distance.data());
  return d;
}

py::tuple py_read(const std::string& path, std::optional<std::size_t> scan) {
  require_file(path);
  PointFile file = run_released([&](const std::atomic<bool>*) { return lsproj::read(path, scan); });
  py::list columns;
  for (const AttributeColumn& a : file.cloud.attributes) {
    py::array column(dtype_of(a.type()), std::vector<py::ssize_t>{static_cast<py::ssize_t>(a.size())});
    if (a.size() > 0) std::memcpy(column.mutable_data(), a.raw(0), a.size() * size_of(a.type()));
    columns.append(py::make_tuple(a.name(), column));
  }
  return py::make_tuple(array_of(file.cloud), columns, PyLayout{file.layout});
}

void py_write(const std::string& path, const py::handle& xyz, const py::list& columns,
              std::optional<PyLayout> layout) {
  PointFile file;
  file.cloud = cloud_of(xyz, "xyz");
  const std::size_t n = file.cloud.size();
  for (const auto& item : columns) {
    const auto pair = item.cast<py::tuple>();
    const std::string name = pair[0].cast<std::string>();
    const auto column = py::array::ensure(pair[1]);
    if (!column || column.ndim() != 1 || static_cast<std::size_t>(column.shape(0)) != n)
      throw py::value_error("attribute '" + name + "' must be a 1-D array of " + std::to_string(n) +
                            " values");
    const auto type = scalar_of(column.dtype());
    if (!type)
      throw py::value_error("attribute '" + name +
                            "' has a dtype lsproj does not store: " + std::string(py::str(column.dtype())));
    const auto contiguous = py::array::ensure(column, py::array::c_style);
    const std::size_t k = file.cloud.add_attribute(name, *type);
    file.cloud.attributes[k].resize(n);
    if (n > 0) std::memcpy(file.cloud.attributes[k].raw(0), contiguous.data(), n * size_of(*type));
  }
  if (layout) file.layout = layout->layout;
  run_released([&](const std::atomic<bool>*) {
    lsproj::write(path, file);
    return 0;
  });
}

// A file job with the module's conventions: threads, memory, progress and Ctrl-C.
struct PyJob {
  std::optional<int> threads;
  py::object memory = py::none();
  std::optional<std::string> temp, report;
  std::optional<std::size_t> chunk_size;
  bool exact = false;
  py::object progress = py::none();
  std::optional<std::size_t> scan;
};

template <class F>
std::string run_job(const PyJob& a, F&& call) {
  JobOptions job = job_of(a.threads);
  if (const auto m = memory_of(a.memory)) job.memory_budget = *m;
  job.temp_dir = a.temp.value_or("");
  job.report = a.report.value_or("");
  if (a.chunk_size) {
    if (*a.chunk_size == 0) throw py::value_error("chunk_size expects an integer >= 1");
    job.chunk_points = *a.chunk_size;
  }
  job.exact = a.exact;
  job.scan = a.scan;
  auto callback = std::make_shared<Callback>();
  callback->fn = a.progress;
  const std::string json = run_released([&](const std::atomic<bool>* cancel) {
    JobOptions j = job;
    j.cancel = cancel;
    callback->cancel = const_cast<std::atomic<bool>*>(cancel);
    if (!callback->fn.is_none())
      j.progress = [callback](const std::string& stage, std::size_t done, std::size_t total) {
        (*callback)(stage, done, total);
      };
    try {
      return call(j).json;
    } catch (const Cancelled&) {
      if (callback->error) std::rethrow_exception(callback->error);
      throw;
    }
  });
  if (callback->error) std::rethrow_exception(callback->error);
  {
    py::gil_scoped_acquire gil;
    callback->fn = py::none();
  }
  return json;
}

// The docstring of a call taking the projection parameters: what the CLI's help says of each.
std::string with_params(const std::string& head) {
  std::string doc =
      head + "\n\nProjection parameters (keywords, as the CLI's options; None or absent: the default):\n";
  for (const ParamDoc& d : param_docs())
    doc +=
        "  " + d.spelled(Spelling::python) + " (" + std::string(d.value) + "): " + std::string(d.help) + "\n";
  return doc;
}

}  // namespace

PYBIND11_MODULE(_lsproj, m) {
  m.doc() = "lsproj: least-squares projection of points onto raw point clouds (thinning, normals, files).";
  m.attr("__version__") = kVersion;

  static py::exception<InputError> format_error(m, "FormatError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      format_error(e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const UsageError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const Cancelled& e) {
      PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
    }
  });

  py::class_<PyIndex, std::shared_ptr<PyIndex>>(
      m, "Index",
      "A cloud's spatial index, built once and reused by project() for many "
      "query sets.")
      .def(py::init(&make_index), py::arg("xyz"), py::kw_only(), py::arg("threads") = py::none(),
           "Index(xyz, *, threads=None): xyz an (N, 3) float64 or float32 array (copied).")
      .def("__len__", [](const PyIndex& i) { return i.cloud.size(); });

  py::class_<PyLayout>(m, "_Layout",
                       "How a file was encoded (header, records, field layout), kept for writing it back.");

  m.def("thin", &py_thin, py::arg("xyz"), py::kw_only(), py::arg("threads") = py::none(),
        with_params(
            "thin(xyz, *, threads=None, **params) -> ndarray (N, 3)\n\n"
            "Every point moved to its projection onto the cloud (spec 5.1), in input order; the same bits as "
            "'lsproj thin' on the same points. threads: worker threads (None: OMP_NUM_THREADS, else "
            "SLURM_CPUS_PER_TASK, else every core); the result does not depend on it.")
            .c_str());
  m.def("project", &py_project, py::arg("cloud"), py::arg("queries"), py::kw_only(),
        py::arg("direction") = py::none(), py::arg("info") = false, py::arg("threads") = py::none(),
        with_params(
            "project(cloud, queries, *, direction=None, info=False, threads=None, **params)\n\n"
            "Each query's projection onto the cloud (an (N, 3) array or an Index): PointLSP, or DP along "
            "direction (x, y, z). Returns the (M, 3) points; with info=True also a dict of 'normal' (M, 3), "
            "'t', 'iterations', 'support' and 'stop' (0 converged, 1 max-iters, 2 min-support), as the "
            "columns of 'lsproj project'.")
            .c_str());
  m.def(
      "normals", &py_normals, py::arg("xyz"), py::kw_only(), py::arg("method") = "fit",
      py::arg("orient") = "mst", py::arg("neighbours") = 10, py::arg("threads") = py::none(),
      with_params(
          "normals(xyz, *, method='fit', orient='mst', neighbours=10, threads=None, **params) -> ndarray (N, "
          "3)\n\n"
          "Oriented unit normals (spec 5.2), as 'lsproj normals' computes them (it writes them as float32). "
          "method: fit (the fitted surface's normal at p*), pca (of the working set) or projection (the "
          "paper's p* - p); orient: mst (one sign over the k-neighbour graph's MST) or none.")
          .c_str());
  m.def(
      "fit_surface", &py_fit_surface, py::arg("xyz"), py::arg("boundary"), py::kw_only(),
      py::arg("corners") = py::none(), py::arg("degree") = 3, py::arg("control") = py::none(),
      py::arg("smoothing") = SurfaceOptions{}.smoothing, py::arg("max_distance") = 0.0,
      py::arg("corrections") = SurfaceOptions{}.corrections, py::arg("threads") = py::none(),
      with_params(
          "fit_surface(xyz, boundary, *, corners=None, degree=3, control=None, smoothing=1e-4, "
          "max_distance=0, corrections=3, threads=None, **params) -> dict\n\n"
          "The points of the cloud inside the closed polyline `boundary` ((K, 3), in order, topologically a "
          "rectangle) fitted with one B-spline surface, as 'lsproj surface' fits it (docs/surface.md). "
          "corners: "
          "the boundary's four corner indices (None: its four sharpest turns); control: (U, V) control "
          "points "
          "(None: generalized cross-validation); max_distance: points farther from the base surface are "
          "dropped (0: 3 h). Returns degree_u, degree_v, knots_u, knots_v, control_points (U, V, 3), report "
          "(rms, max, points_used, points_outside, points_far, iterations, converged, corrections, "
          "fold_overs, "
          "corners), and per point used: used (its index in xyz), u, v and distance. A bad boundary or "
          "region "
          "raises ValueError saying what is wrong.")
          .c_str());
  m.def("_read", &py_read, py::arg("path"), py::arg("scan") = py::none());
  m.def("_write", &py_write, py::arg("path"), py::arg("xyz"), py::arg("columns"),
        py::arg("layout") = py::none());

  const auto job_args = [](const char* head) {
    return with_params(
        std::string(head) +
        "\n\nJob options: memory (bytes, or '4G'; default 90 % of physical memory: thin and project "
        "run out of core past it with the same bytes), threads, temp (the temporaries' directory; "
        "default the output's), chunk_size (points per read), exact (the direct evaluation), report "
        "(a JSON file written as well), progress (a callable(stage, done, total), called with the "
        "GIL), scan (an E57 input's one scan, numbered from 0; default every scan, posed and merged). "
        "Returns the report as a dict.");
  };
  m.def(
      "_thin_file",
      [](const std::string& input, const std::string& output, const PyJob& job, const py::kwargs& kw) {
        const Params params = params_of(kw, "thin_file");
        require_file(input);
        return run_job(job, [&](const JobOptions& j) { return thin_file(input, output, params, j); });
      },
      py::arg("input"), py::arg("output"), py::arg("job"),
      job_args("thin_file(input, output, **options) -> dict").c_str());
  m.def(
      "_project_file",
      [](const std::string& cloud, const std::string& queries, const std::string& output,
         std::optional<std::vector<double>> direction, const PyJob& job, const py::kwargs& kw) {
        const Params params = params_of(kw, "project_file");
        require_file(cloud);
        require_file(queries);
        const std::optional<Vec3> d = direction_of(direction);
        return run_job(
            job, [&](const JobOptions& j) { return project_file(cloud, queries, output, params, j, d); });
      },
      py::arg("cloud"), py::arg("queries"), py::arg("output"), py::arg("direction"), py::arg("job"));
  m.def(
      "_normals_file",
      [](const std::string& input, const std::string& output, const PyJob& job, const py::kwargs& kw) {
        const Params params = params_of(kw, "normals_file");
        require_file(input);
        return run_job(job, [&](const JobOptions& j) { return normals_file(input, output, params, {}, j); });
      },
      py::arg("input"), py::arg("output"), py::arg("job"));
  m.def(
      "_translate_file",
      [](const std::string& input, const std::string& output, const PyJob& job) {
        require_file(input);
        return run_job(job, [&](const JobOptions& j) { return translate_file(input, output, j); });
      },
      py::arg("input"), py::arg("output"), py::arg("job"));

  py::class_<PyJob>(m, "_Job").def(
      py::init([](std::optional<int> threads, py::object memory, std::optional<std::string> temp,
                  std::optional<std::string> report, std::optional<std::size_t> chunk_size, bool exact,
                  py::object progress, std::optional<std::size_t> scan) {
        if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
          throw py::type_error("progress must be callable");
        return PyJob{threads,
                     std::move(memory),
                     std::move(temp),
                     std::move(report),
                     chunk_size,
                     exact,
                     std::move(progress),
                     scan};
      }),
      py::arg("threads") = py::none(), py::arg("memory") = py::none(), py::arg("temp") = py::none(),
      py::arg("report") = py::none(), py::arg("chunk_size") = py::none(), py::arg("exact") = false,
      py::arg("progress") = py::none(), py::arg("scan") = py::none());
  m.attr("_param_names") = [] {
    py::list names;
    for (const ParamDoc& d : param_docs()) names.append(d.spelled(Spelling::python));
    return names;
  }();
}
