#include "mlg_stereo/weights/torch_checkpoint.hpp"

#include <algorithm>

#include "detail.hpp"
#include "mlg_stereo/weights/pickle_reader.hpp"
#include "mlg_stereo/weights/zip_reader.hpp"

namespace mlg_stereo {
namespace {

constexpr uint64_t kMaxPickleBytes = uint64_t(256) << 20;

// torch.save writes "<archive>/data.pkl"; the archive folder name varies with the file name.
std::string find_archive(const ZipReader& zip) {
  for (const auto& e : zip.entries()) {
    const size_t slash = e.name.find('/');
    if (slash != std::string::npos && slash > 0 && e.name.substr(slash) == "/data.pkl") return e.name.substr(0, slash);
  }
  throw std::runtime_error(zip.path() +
                           ": no <archive>/data.pkl entry: not a torch.save zip file (files from PyTorch < 1.6 "
                           "and TorchScript archives are not supported)");
}

bool is_big_endian(ZipReader& zip, const std::string& archive) {
  const ZipReader::Entry* e = zip.find(archive + "/byteorder");
  if (!e) return false;  // older writers omit it; they were little-endian
  const std::string order = zip.read_string(*e, 16);
  if (order == "little") return false;
  if (order == "big") return true;
  throw std::runtime_error(zip.path() + ": unknown byteorder \"" + order + "\"");
}

void swap_bytes(torch::Tensor& t) {
  const size_t item = t.element_size();
  auto* p = static_cast<unsigned char*>(t.data_ptr());
  for (int64_t i = 0; i < t.numel(); ++i, p += item) std::reverse(p, p + item);
}

torch::Tensor load_storage(ZipReader& zip, const std::string& archive, bool big_endian, const std::string& key,
                           torch::ScalarType dtype, uint64_t numel) {
  const std::string name = archive + "/data/" + key;
  const ZipReader::Entry* e = zip.find(name);
  if (!e) throw std::runtime_error(zip.path() + ": storage \"" + key + "\" has no zip entry " + name);
  const auto bytes = detail::checked_mul(numel, c10::elementSize(dtype));
  // Checked before allocating: the zip entry size has itself been checked against the file size.
  if (!bytes || *bytes > e->size)
    throw std::runtime_error(zip.path() + ": storage \"" + key + "\" claims " + std::to_string(numel) + " elements of " +
                             std::string(c10::toString(dtype)) + " but its zip entry holds " + std::to_string(e->size) +
                             " bytes");
  torch::Tensor t = torch::empty({int64_t(numel)}, torch::TensorOptions().dtype(dtype == torch::kBool ? torch::kByte : dtype));
  zip.read(*e, t.data_ptr(), *bytes);
  if (big_endian && t.element_size() > 1) swap_bytes(t);
  // A bool byte other than 0/1 is undefined behaviour in torch; normalise.
  return dtype == torch::kBool ? t.ne(0) : t;
}

}  // namespace

TensorMap load_torch_checkpoint(const std::string& path) {
  ZipReader zip(path);
  const std::string archive = find_archive(zip);
  const bool big_endian = is_big_endian(zip, archive);
  const std::string program = zip.read_string(*zip.find(archive + "/data.pkl"), kMaxPickleBytes);
  PickleLimits limits;
  // Views may legitimately copy out of shared storages; never more than a few times the file itself.
  limits.max_copied_bytes = 4 * zip.file_size() + (uint64_t(64) << 20);
  const StorageLoader loader = [&](const std::string& key, torch::ScalarType dtype, uint64_t numel) {
    return load_storage(zip, archive, big_endian, key, dtype, numel);
  };
  return unpickle_tensors(program, loader, path, limits);
}

}  // namespace mlg_stereo
