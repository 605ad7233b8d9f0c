// Which robots a reader still hears: learns each robot's writer from its
// samples and reports a robot lost when its writer's liveliness lease expires
// (within the lease, from the reader's liveliness-changed status), when the
// writer is deleted (its instance turns NOT_ALIVE_NO_WRITERS), or when it is no
// longer matched (its participant's lease expired). In Cyclone 0.10.2 a remote
// writer whose lease expires leaves no NOT_ALIVE_NO_WRITERS sample behind, so
// the status is the only prompt sign of a killed neighbour.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <dds/dds.h>

namespace corral::net {

class RobotLiveness {
 public:
  // For every sample taken from the reader (valid or not): a valid one marks
  // its robot alive, a NOT_ALIVE_NO_WRITERS one lost.
  void Observe(uint32_t robot_id, const dds_sample_info_t& info);

  // Checks the reader's liveliness status (Poll owns it: do not read it
  // elsewhere) and matched writers. Returns the robots lost since the last
  // call, each once until it is heard again. A second writer lost within the
  // same lease is reported by the latest when its participant's lease expires.
  std::vector<uint32_t> Poll(dds_entity_t reader);

  bool alive(uint32_t robot_id) const { return writers_.count(robot_id) > 0; }
  std::vector<uint32_t> alive_robots() const;

 private:
  void Lose(uint32_t robot_id, std::vector<uint32_t>* lost);

  std::map<uint32_t, dds_instance_handle_t> writers_;  // robot -> its writer's publication handle
  std::vector<uint32_t> lost_;                         // found by Observe, not yet reported
};

}  // namespace corral::net
