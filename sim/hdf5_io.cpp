#include "sim/hdf5_io.hpp"

#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "sim/errors.hpp"

namespace knitcal::h5 {

namespace {

struct Quiet {
  // HDF5 prints its own error stack to stderr; our messages say enough.
  Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const Quiet quiet_once;

void check(herr_t status, const std::string& what) {
  if (status < 0) throw InputError("HDF5: " + what + " failed");
}

hid_t checked(hid_t id, const std::string& what) {
  if (id < 0) throw InputError("HDF5: " + what + " failed");
  return id;
}

template <class T>
void write_impl(hid_t file, const std::string& path, const std::vector<T>& data,
                const std::vector<std::uint64_t>& dims, hid_t type, const std::string& units,
                const std::string& file_name) {
  std::uint64_t count = 1;
  for (auto d : dims) count *= d;
  if (count != data.size())
    throw std::logic_error("HDF5 write " + path + ": dims do not match data size");
  std::vector<hsize_t> hd(dims.begin(), dims.end());
  const hid_t space = checked(H5Screate_simple(static_cast<int>(hd.size()), hd.data(), nullptr),
                              "dataspace for " + path);
  const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  if (count >= 4096 && !hd.empty()) {
    std::vector<hsize_t> chunk = hd;
    chunk[0] = std::min<hsize_t>(hd[0], std::max<hsize_t>(1, 65536 / std::max<hsize_t>(1, count / hd[0])));
    H5Pset_chunk(plist, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_shuffle(plist);
    H5Pset_deflate(plist, 4);
  }
  const hid_t set = H5Dcreate2(file, path.c_str(), type, space, H5P_DEFAULT, plist, H5P_DEFAULT);
  H5Pclose(plist);
  H5Sclose(space);
  checked(set, "creating dataset " + path + " in " + file_name);
  if (count > 0) check(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
                       "writing " + path);
  H5Dclose(set);
  (void)units;
}

template <class T>
std::vector<T> read_impl(hid_t file, const std::string& path, hid_t type,
                         std::vector<std::uint64_t>* dims, const std::string& file_name) {
  const hid_t set = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  if (set < 0) throw InputError(file_name + ": no dataset '" + path + "'");
  const hid_t space = H5Dget_space(set);
  const int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> hd(rank);
  H5Sget_simple_extent_dims(space, hd.data(), nullptr);
  std::uint64_t count = 1;
  for (auto d : hd) count *= d;
  std::vector<T> out(count);
  if (count > 0 && H5Dread(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
    H5Sclose(space);
    H5Dclose(set);
    throw InputError(file_name + ": cannot read dataset '" + path + "'");
  }
  H5Sclose(space);
  H5Dclose(set);
  if (dims) dims->assign(hd.begin(), hd.end());
  return out;
}

hid_t open_object(hid_t file, const std::string& object, const std::string& file_name) {
  const hid_t obj = H5Oopen(file, object.c_str(), H5P_DEFAULT);
  if (obj < 0) throw InputError(file_name + ": no object '" + object + "'");
  return obj;
}

void replace_attr(hid_t obj, const std::string& name) {
  if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
}

}  // namespace

File File::create(const std::string& path) {
  File f;
  f.path_ = path;
  f.tmp_path_ = path + ".tmp";
  f.writable_ = true;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent))
    throw InputError(path + ": output folder '" + parent.string() + "' does not exist");
  f.id_ = H5Fcreate(f.tmp_path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f.id_ < 0) throw InputError(path + ": cannot create the file (is the folder writable?)");
  return f;
}

File File::open(const std::string& path) {
  File f;
  f.path_ = path;
  if (!std::filesystem::exists(path)) throw InputError(path + ": no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(path + ": not an HDF5 file");
  f.id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f.id_ < 0) throw InputError(path + ": cannot open");
  return f;
}

File::File(File&& o) noexcept { *this = std::move(o); }
File& File::operator=(File&& o) noexcept {
  if (this != &o) {
    close();
    id_ = o.id_;
    path_ = std::move(o.path_);
    tmp_path_ = std::move(o.tmp_path_);
    writable_ = o.writable_;
    o.id_ = -1;
    o.tmp_path_.clear();
  }
  return *this;
}

void File::close() {
  if (id_ >= 0) {
    H5Fclose(id_);
    id_ = -1;
    if (writable_ && !tmp_path_.empty()) std::remove(tmp_path_.c_str());
  }
}

File::~File() { close(); }

void File::commit() {
  if (!writable_ || id_ < 0) throw std::logic_error("commit on a file not open for writing");
  check(H5Fclose(id_), "closing " + tmp_path_);
  id_ = -1;
  std::error_code ec;
  std::filesystem::rename(tmp_path_, path_, ec);
  if (ec) {
    // No partial output: the finished temporary goes too.
    std::remove(tmp_path_.c_str());
    tmp_path_.clear();
    throw InputError(path_ + ": cannot rename the finished file into place: " + ec.message());
  }
  tmp_path_.clear();
}

void File::flush() {
  if (id_ >= 0) H5Fflush(id_, H5F_SCOPE_GLOBAL);
}

void File::create_group(const std::string& path) {
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t g = H5Gcreate2(id_, path.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Pclose(lcpl);
  checked(g, "creating group " + path);
  H5Gclose(g);
}

bool File::exists(const std::string& path) const {
  return H5Lexists(id_, path.c_str(), H5P_DEFAULT) > 0;
}

void File::write(const std::string& path, const std::vector<double>& data,
                 const std::vector<std::uint64_t>& dims, const std::string& units) {
  write_impl(id_, path, data, dims, H5T_NATIVE_DOUBLE, units, path_);
  if (!units.empty()) attr(path, "units", units);
}
void File::write(const std::string& path, const std::vector<std::int32_t>& data,
                 const std::vector<std::uint64_t>& dims, const std::string& units) {
  write_impl(id_, path, data, dims, H5T_NATIVE_INT32, units, path_);
  if (!units.empty()) attr(path, "units", units);
}
void File::write(const std::string& path, const std::vector<std::uint8_t>& data,
                 const std::vector<std::uint64_t>& dims, const std::string& units) {
  write_impl(id_, path, data, dims, H5T_NATIVE_UINT8, units, path_);
  if (!units.empty()) attr(path, "units", units);
}

void File::attr(const std::string& object, const std::string& name, const std::string& value) {
  const hid_t obj = open_object(id_, object, path_);
  replace_attr(obj, name);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, std::max<size_t>(1, value.size()));
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const char pad = '\0';
  check(H5Awrite(a, type, value.empty() ? &pad : value.data()), "attribute " + name);
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
  H5Oclose(obj);
}

void File::attr(const std::string& object, const std::string& name, double value,
                const std::string& units) {
  const hid_t obj = open_object(id_, object, path_);
  replace_attr(obj, name);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(a, H5T_NATIVE_DOUBLE, &value), "attribute " + name);
  H5Aclose(a);
  H5Sclose(space);
  H5Oclose(obj);
  if (!units.empty()) attr(object, name + "_units", units);
}

void File::attr(const std::string& object, const std::string& name, std::int64_t value) {
  const hid_t obj = open_object(id_, object, path_);
  replace_attr(obj, name);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(a, H5T_NATIVE_INT64, &value), "attribute " + name);
  H5Aclose(a);
  H5Sclose(space);
  H5Oclose(obj);
}

std::vector<double> File::read_doubles(const std::string& path,
                                       std::vector<std::uint64_t>* dims) const {
  return read_impl<double>(id_, path, H5T_NATIVE_DOUBLE, dims, path_);
}
std::vector<std::int32_t> File::read_ints(const std::string& path,
                                          std::vector<std::uint64_t>* dims) const {
  return read_impl<std::int32_t>(id_, path, H5T_NATIVE_INT32, dims, path_);
}

bool File::has_attr(const std::string& object, const std::string& name) const {
  if (object != "/" && !exists(object)) return false;
  const hid_t obj = H5Oopen(id_, object.c_str(), H5P_DEFAULT);
  if (obj < 0) return false;
  const bool has = H5Aexists(obj, name.c_str()) > 0;
  H5Oclose(obj);
  return has;
}

std::string File::read_attr_string(const std::string& object, const std::string& name) const {
  const hid_t obj = open_object(id_, object, path_);
  const hid_t a = H5Aopen(obj, name.c_str(), H5P_DEFAULT);
  if (a < 0) {
    H5Oclose(obj);
    throw InputError(path_ + ": '" + object + "' has no attribute '" + name + "'");
  }
  const hid_t ftype = H5Aget_type(a);
  const size_t size = H5Tget_size(ftype);
  const hid_t mtype = H5Tcopy(H5T_C_S1);
  H5Tset_size(mtype, size);
  H5Tset_strpad(mtype, H5T_STR_NULLPAD);
  std::string out(size, '\0');
  H5Aread(a, mtype, out.data());
  H5Tclose(mtype);
  H5Tclose(ftype);
  H5Aclose(a);
  H5Oclose(obj);
  out.resize(out.find('\0') == std::string::npos ? out.size() : out.find('\0'));
  return out;
}

double File::read_attr_double(const std::string& object, const std::string& name) const {
  const hid_t obj = open_object(id_, object, path_);
  const hid_t a = H5Aopen(obj, name.c_str(), H5P_DEFAULT);
  if (a < 0) {
    H5Oclose(obj);
    throw InputError(path_ + ": '" + object + "' has no attribute '" + name + "'");
  }
  double v = 0;
  H5Aread(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
  H5Oclose(obj);
  return v;
}

std::int64_t File::read_attr_int(const std::string& object, const std::string& name) const {
  const hid_t obj = open_object(id_, object, path_);
  const hid_t a = H5Aopen(obj, name.c_str(), H5P_DEFAULT);
  if (a < 0) {
    H5Oclose(obj);
    throw InputError(path_ + ": '" + object + "' has no attribute '" + name + "'");
  }
  std::int64_t v = 0;
  H5Aread(a, H5T_NATIVE_INT64, &v);
  H5Aclose(a);
  H5Oclose(obj);
  return v;
}

}  // namespace knitcal::h5
