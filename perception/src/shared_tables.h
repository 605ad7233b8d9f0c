// Tables a detector builds from its settings alone (a tag family's decode
// table, a camera's pixel tables), shared by every detector alive that would
// build the same ones: the robots of a rendered team have one camera, and
// their tables are the setup's largest cost.
#pragma once

#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "corral/perception/camera_model.h"

namespace corral::internal {

// A key of exact bits: tables built from equal keys are the same bits.
class TableKey {
 public:
  TableKey& Add(double v) {
    uint64_t b;
    std::memcpy(&b, &v, sizeof b);
    bits_.push_back(b);
    return *this;
  }
  TableKey& Add(int v) {
    bits_.push_back(static_cast<uint64_t>(static_cast<int64_t>(v)));
    return *this;
  }
  // The camera's model, parameters and image size (not its calibration's
  // accuracy, which no table depends on).
  TableKey& Add(const Camera& camera) {
    Add(static_cast<int>(camera.model.index())).Add(camera.width).Add(camera.height);
    return AddAll(camera.Params());
  }
  template <typename Derived>
  TableKey& AddAll(const Eigen::DenseBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) Add(static_cast<double>(m(i)));
    return *this;
  }
  bool operator<(const TableKey& other) const { return bits_ < other.bits_; }

 private:
  std::vector<uint64_t> bits_;
};

// Per key, the tables while some detector holds them. Get builds them when
// none is alive, outside the cache's lock, so that tables of different keys
// build side by side while the builders of one key wait for the first.
template <typename Tables>
class SharedTables {
 public:
  // build: std::shared_ptr<const Tables>(), null when they cannot be built
  // (then nothing is kept and null returned).
  template <typename Build>
  std::shared_ptr<const Tables> Get(const TableKey& key, Build&& build) {
    std::shared_ptr<Entry> entry;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      std::erase_if(entries_, [](const auto& e) {
        return e.second.use_count() == 1 && e.second->tables.expired();
      });
      std::shared_ptr<Entry>& slot = entries_[key];
      if (!slot) slot = std::make_shared<Entry>();
      entry = slot;
    }
    const std::lock_guard<std::mutex> lock(entry->mutex);
    if (std::shared_ptr<const Tables> alive = entry->tables.lock()) return alive;
    std::shared_ptr<const Tables> built = build();
    entry->tables = built;
    return built;
  }

 private:
  struct Entry {
    std::mutex mutex;
    std::weak_ptr<const Tables> tables;
  };
  std::mutex mutex_;
  std::map<TableKey, std::shared_ptr<Entry>> entries_;
};

}  // namespace corral::internal
