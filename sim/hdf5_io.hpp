#pragma once
// A small RAII layer over the HDF5 C API for result files (STYLE.md: one group
// per item, units as string attributes, C-order datasets, gzip + shuffle for
// large arrays). Files are written under a temporary name and renamed on
// commit(), so an interrupted or failed write leaves no partial result.
#include <cstdint>
#include <string>
#include <vector>

namespace knitcal::h5 {

class File {
 public:
  // Creates `path + ".tmp"`; commit() renames it to `path`. Without commit(),
  // the destructor removes the temporary file.
  static File create(const std::string& path);
  // Opens an existing file read-only.
  static File open(const std::string& path);
  File(File&&) noexcept;
  File& operator=(File&&) noexcept;
  ~File();

  void commit();
  // Flushes what has been written so far (a long run keeps finished work).
  void flush();

  void create_group(const std::string& path);
  bool exists(const std::string& path) const;

  void write(const std::string& path, const std::vector<double>& data,
             const std::vector<std::uint64_t>& dims, const std::string& units = "");
  void write(const std::string& path, const std::vector<std::int32_t>& data,
             const std::vector<std::uint64_t>& dims, const std::string& units = "");
  void write(const std::string& path, const std::vector<std::uint8_t>& data,
             const std::vector<std::uint64_t>& dims, const std::string& units = "");

  // Attributes on a group or dataset (`object` = its path, "/" for the root).
  void attr(const std::string& object, const std::string& name, const std::string& value);
  void attr(const std::string& object, const std::string& name, double value,
            const std::string& units = "");
  void attr(const std::string& object, const std::string& name, std::int64_t value);

  std::vector<double> read_doubles(const std::string& path, std::vector<std::uint64_t>* dims =
                                                                  nullptr) const;
  std::vector<std::int32_t> read_ints(const std::string& path,
                                      std::vector<std::uint64_t>* dims = nullptr) const;
  std::string read_attr_string(const std::string& object, const std::string& name) const;
  double read_attr_double(const std::string& object, const std::string& name) const;
  std::int64_t read_attr_int(const std::string& object, const std::string& name) const;
  bool has_attr(const std::string& object, const std::string& name) const;

  const std::string& path() const { return path_; }

 private:
  File() = default;
  void close();
  std::int64_t id_ = -1;
  std::string path_, tmp_path_;
  bool writable_ = false;
};

}  // namespace knitcal::h5
