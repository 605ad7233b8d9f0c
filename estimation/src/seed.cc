// TeamEstimator's closed-form seeds (seed.h).
#include "seed.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <unordered_map>
#include <utility>

namespace corral::estimation_internal {
namespace {

// A planar pose with its rotation evaluated.
struct Frame2 {
  double x = 0, y = 0, c = 1, s = 0;
  Frame2() = default;
  explicit Frame2(const PoseVec& p) : x(p.x()), y(p.y()), c(std::cos(p.z())), s(std::sin(p.z())) {}
};

// How well a detection agrees with a placement, in [0, 1]: the mean over its
// rays of 1 - (m / distance)^2, m [m] the ray's miss distance from the point
// it predicts; 0 when any ray misses by more than `distance` or points away.
// A truncated quadratic: a count of agreeing detections that prefers the ones
// that agree closely, so coincidences lose ties to the truth.
double Agreement(const View& v, const Frame2& robot_i_from_observer,
                 const Frame2& robot_i_from_target, double distance) {
  const Frame2& o = robot_i_from_observer;
  const Frame2& t = robot_i_from_target;
  // observer_from_target.
  const double dx = t.x - o.x, dy = t.y - o.y;
  const double tx = o.c * dx + o.s * dy, ty = -o.s * dx + o.c * dy;
  if (v.count == 1 && v.b().kind == Detection::Kind::kCollar) {
    // Its point is on the target's axis (x = y = 0: the rotation adds only
    // zeros, the same bits), so the target's heading does not matter.
    const Eigen::Vector3d to = Eigen::Vector3d(tx, ty, v.point[0].z()) - v.origin;
    const double along = to.dot(v.direction[0]);
    if (!(along > 0)) return 0;
    const double miss2 = (to - along * v.direction[0]).squaredNorm() / (distance * distance);
    if (!(miss2 <= 1)) return 0;
    return 1 - miss2;
  }
  const double c = o.c * t.c + o.s * t.s, s = o.c * t.s - o.s * t.c;
  double sum = 0;
  for (int k = 0; k < v.count; ++k) {
    const Eigen::Vector3d& p = v.point[k];
    const Eigen::Vector3d to =
        Eigen::Vector3d(c * p.x() - s * p.y() + tx, s * p.x() + c * p.y() + ty, p.z()) - v.origin;
    const double along = to.dot(v.direction[k]);
    const double miss2 = (to - along * v.direction[k]).squaredNorm() / (distance * distance);
    if (!(along > 0) || !(miss2 <= 1)) return 0;
    sum += 1 - miss2;
  }
  return sum / v.count;
}

constexpr double kMinGain = 1e-9;  // a move must gain more [agreements]

// A move of the search: robot `robot` or the object to `pose`, its heading
// estimated (full) or held.
struct Move {
  double gain = 0;
  bool full = false;
  bool is_object = false;
  int robot = 0;
  PoseVec pose = PoseVec::Zero();
};

bool SameBits(const PoseVec& a, const PoseVec& b) {
  return std::memcmp(a.data(), b.data(), sizeof(PoseVec)) == 0;
}

bool SameMove(const Move& a, const Move& b) {
  return a.full == b.full && a.is_object == b.is_object && a.robot == b.robot &&
         SameBits(a.pose, b.pose);
}

// a_from_b * b_from_c as Compose computes it (observations.cc), a's rotation
// taken from its frame: the same bits without another sincos.
PoseVec ComposeWith(const Frame2& a, double a_theta, const PoseVec& b_from_c) {
  return PoseVec(a.x + (a.c * b_from_c.x() - a.s * b_from_c.y()),
                 a.y + (a.s * b_from_c.x() + a.c * b_from_c.y()),
                 WrapAngle(a_theta + b_from_c.z()));
}

// A cache key: the bits of up to four doubles.
struct Key {
  std::array<uint64_t, 4> bits{};
  bool operator==(const Key& k) const {
    return bits[0] == k.bits[0] && bits[1] == k.bits[1] && bits[2] == k.bits[2] &&
           bits[3] == k.bits[3];
  }
};

struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (const uint64_t b : k.bits) {
      h ^= b + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
      h *= 0xff51afd7ed558ccdull;
    }
    return static_cast<size_t>(h ^ (h >> 33));
  }
};

Key KeyOf(const double* values, int count, double extra = 0) {
  Key k;
  std::memcpy(k.bits.data(), values, count * sizeof(double));
  std::memcpy(&k.bits[count], &extra, sizeof(double));
  return k;
}

// The search Seed describes (at the end of this file). Its per-view
// constants (entities, inverse poses, azimuths, mutual headings) are computed
// once per Seed, not per candidate; its entities' frames are kept in arrays
// beside the Placement (entity r < n is model.robots' r-th robot, n the
// object).
//
// The climb's steps are incremental. An entity's best move depends only on
// its own pose and on the entities a view links it to, so a move marks only
// those to be evaluated again, and each step compares the entities' cached
// best moves. A candidate's score is the sum, in the views' order, of one
// agreement per view linking its entity to another; each agreement is cached
// at the candidate's site (where it comes from) with the state of that other
// end it was computed from (placed, full, pose bits), so after a move only
// the agreements with the moved entity, and those of candidates whose pose
// changed, are computed again, and a climb that passes through a state an
// earlier seed's climb passed through reuses them. An agreement with a view
// of the entity's collar depends on its position only (the collar's point is
// on its axis), so the candidates of one position share those. The sums are
// the same additions in the same order as a plain rescoring: the seeds are
// the same bits as the plain search's (tests/estimation/seed_test).
class Search {
 public:
  Search(int self_id, const TeamModel& model, const std::vector<View>& views,
         const EstimatorOptions& options, const TeamEstimate* previous);
  Placement Run();
  // Places the entities of `placement` (false when it names robot i or a
  // robot the model does not know); whether every view agrees with it.
  bool Load(const Placement& placement);
  bool AllAgree() const;
  // The climb from the current placement.
  Placement Climb();

 private:
  // Per view: its ends' entities, and the constants of its candidates.
  struct ViewInfo {
    int observer = 0, target = 0;  // entities; target n for a tag
    bool is_tag = false;
    std::optional<PoseVec> object_from_observer;  // Inverse(observer_from_object)
    // Its view of the target's position in the observer's frame and that
    // direction's azimuth [rad], when at least 5 cm away.
    std::optional<Eigen::Vector2d> in_observer;
    double azimuth = 0;
    // Collars: the headings of the target that turn each of its collar views
    // of the observer onto the direction target -> observer (views' order).
    std::vector<double> mutual_headings;
  };
  // One view's vote on the placement of an entity: its agreement with the
  // other end, which the entity observes (observes) or is observed by.
  // by_pose: it depends on the entity's heading (else only on its position,
  // and only full poses of a robot receive it); index: its place in a cache
  // entry.
  struct Slot {
    const View* view = nullptr;
    int other = 0;
    bool observes = false;
    bool by_pose = false;
    int index = 0;
  };
  // The cached agreements of an entity's candidates by site (where the
  // candidate comes from), `width` per site, each with the state id of the
  // other end it was computed from; a site's cells are cleared when its
  // candidate's key (position or pose bits) changes.
  struct Cell {
    double value = 0;
    uint32_t stamp = std::numeric_limits<uint32_t>::max();  // no state's
  };
  struct Sites {
    int width = 0;
    std::vector<int32_t> offset;  // into cells; -1 until the site is used
    std::vector<Key> key;
    std::vector<Cell> cells;
    void Resize(int sites, int cells_per_site);
    Cell* At(int site, const Key& k);
  };
  // A candidate: its pose, full or not, its position site and (full) its pose
  // site.
  struct Candidate {
    PoseVec pose;
    bool full = false;
    int position = 0, site = 0;
    const Frame2* frame = nullptr;  // Frame2(pose) when known
  };
  // Where a robot's candidates come from, in the order RobotCandidates takes
  // them: a view of its collar (a position, and full poses from the mutual
  // headings) or its own view of the object with a pose; its position site,
  // its first pose site.
  struct Source {
    const View* view = nullptr;
    bool collar = false;
    int position = 0, pose = 0;
  };

  void Reset();
  void Apply(const Move& m);
  void Place(int e, const PoseVec& pose);
  // Entity e's state id: 0 unplaced, else one per (pose bits, full).
  void Stamp(int e);
  // The sum of the votes on entity e at `pose`, full or not, in slots_[e]'s
  // order; `position` and `site` its sites (0: the current pose's), `known`
  // Frame2(pose) or null.
  double ScoreOf(int e, const PoseVec& pose, bool full, int position, int site,
                 const Frame2* known);
  // Robot e's candidates from the current placement, into
  // candidates_; distinct_positions drops positions equal to an earlier one
  // (their candidates repeat the earlier ones').
  void RobotCandidates(int e, bool distinct_positions);
  // Entity e's moves that raise the agreement, into *all in the order found,
  // or only the first of the largest gain, ties to full poses (returned).
  std::optional<Move> Evaluate(int e, std::vector<Move>* all);
  // An upper bound on the gain of entity e's moves (the number of votes a
  // full pose would receive, less its current score), up to rounding.
  double MaxGain(int e);
  // Every move that raises the agreement, largest gain first, ties to full
  // poses then to the order found.
  std::vector<Move> AllMoves();
  double Total(bool* all_agree);

  const int self_;  // entity
  const int n_;     // robots
  const double distance_;
  const int max_seeds_;
  const size_t max_steps_;
  const std::vector<View>& views_;
  std::vector<int> ids_;  // robot ids by entity
  std::vector<ViewInfo> info_;
  std::vector<const View*> tags_;                      // tag views
  std::vector<std::vector<const View*>> observed_by_;  // per robot entity
  std::vector<double> held_;  // an unobserved heading when never placed [rad]
  // Per entity: its slots (robots: the views linking it, in views' order;
  // the object: the tag views), their counts by_pose and not, the entities
  // they link it to.
  std::vector<std::vector<Slot>> slots_;
  std::vector<int> pose_slots_, position_slots_;
  std::vector<std::vector<int>> linked_;
  // The placement and its entities' frames and state ids.
  Placement state_;
  std::vector<char> placed_, full_;
  std::vector<PoseVec> pose_;
  std::vector<Frame2> frame_;
  std::vector<uint32_t> state_id_;
  std::vector<std::unordered_map<Key, uint32_t, KeyHash>> ids_of_;
  // The climb's cached best move per entity, and which must be evaluated
  // again.
  std::vector<std::optional<Move>> best_;
  std::vector<char> dirty_;
  // Per entity: the agreements at a position (votes by_pose false) and at a
  // pose (by_pose true).
  std::vector<Sites> at_position_, at_pose_;
  // A heading from a robot's view at one of its positions, and what it was
  // computed from (position bits, the seen entity's state id) and its
  // frame; ok: the position is not on that entity.
  struct Heading {
    Key input;
    bool used = false, ok = false;
    double theta = 0;
    Frame2 frame;
  };
  std::vector<std::vector<Heading>> headings_;  // per robot entity, as its heading sites
  // Per robot entity: its sources; the first of its pose sites for headings
  // from its own views (position site q, view r of observed_by_: heading_
  // + q * observed_by_.size() + r).
  std::vector<std::vector<Source>> sources_;
  std::vector<int> heading_;
  // Scratch, kept to not allocate per step.
  std::vector<Candidate> candidates_;
  std::vector<std::pair<Eigen::Vector2d, int>> positions_;  // and their sites
};

Search::Search(int self_id, const TeamModel& model, const std::vector<View>& views,
               const EstimatorOptions& options, const TeamEstimate* previous)
    : self_(static_cast<int>(std::distance(model.robots.begin(), model.robots.find(self_id)))),
      n_(static_cast<int>(model.robots.size())),
      distance_(options.consensus_distance),
      max_seeds_(options.max_seeds),
      max_steps_(4 * (model.robots.size() + 1)),
      views_(views) {
  std::map<int, int> entity;
  for (const auto& [id, unused] : model.robots) {
    entity[id] = static_cast<int>(ids_.size());
    ids_.push_back(id);
    double held = 0;
    if (previous) {
      if (const NeighbourEstimate* e = previous->Find(id)) held = e->estimate.robot.pose.theta;
    }
    held_.push_back(held);
  }
  observed_by_.resize(n_);
  slots_.resize(n_ + 1);
  pose_slots_.resize(n_ + 1);
  position_slots_.resize(n_ + 1);
  auto add_slot = [&](int e, const View* v, int other, bool observes, bool by_pose) {
    int& count = by_pose ? pose_slots_[e] : position_slots_[e];
    slots_[e].push_back({v, other, observes, by_pose, count++});
  };
  info_.resize(views.size());
  for (size_t k = 0; k < views.size(); ++k) {
    const View& v = views[k];
    ViewInfo& i = info_[k];
    i.observer = entity.at(v.b().observer);
    i.is_tag = v.b().kind == Detection::Kind::kTag;
    i.target = i.is_tag ? n_ : entity.at(v.b().target);
    add_slot(i.observer, &v, i.target, true, true);
    observed_by_[i.observer].push_back(&v);
    if (i.is_tag) {
      tags_.push_back(&v);
    } else {
      add_slot(i.target, &v, i.observer, false, false);
    }
    if (v.observer_from_object) i.object_from_observer = Inverse(*v.observer_from_object);
    const std::optional<Eigen::Vector2d> in_observer =
        v.observer_from_object ? std::optional<Eigen::Vector2d>(v.observer_from_object->head<2>())
                               : v.collar;
    if (in_observer && !(in_observer->norm() < 0.05)) {
      i.in_observer = in_observer;
      i.azimuth = std::atan2(in_observer->y(), in_observer->x());
    }
    if (!i.is_tag && v.collar) {
      for (const View& w : views) {
        if (w.b().observer != v.b().target || w.b().target != v.b().observer || !w.collar) continue;
        i.mutual_headings.push_back(WrapAngle(std::atan2(-v.collar->y(), -v.collar->x()) -
                                              std::atan2(w.collar->y(), w.collar->x())));
      }
    }
  }
  for (const View* v : tags_) add_slot(n_, v, info_[v - views_.data()].observer, false, true);
  linked_.resize(n_ + 1);
  for (int e = 0; e <= n_; ++e) {
    for (const Slot& slot : slots_[e]) linked_[e].push_back(slot.other);
    std::sort(linked_[e].begin(), linked_[e].end());
    linked_[e].erase(std::unique(linked_[e].begin(), linked_[e].end()), linked_[e].end());
  }
  placed_.resize(n_ + 1);
  full_.resize(n_ + 1);
  pose_.resize(n_ + 1);
  frame_.resize(n_ + 1);
  state_id_.resize(n_ + 1);
  ids_of_.resize(n_ + 1);
  best_.resize(n_ + 1);
  dirty_.resize(n_ + 1);
  // Sites: robots' as Source and heading_ say, the object's 0 and 1 + k for
  // tag view k.
  sources_.resize(n_);
  heading_.resize(n_);
  at_position_.resize(n_ + 1);
  at_pose_.resize(n_ + 1);
  std::vector<int> positions(n_, 1), poses(n_, 1);
  for (size_t k = 0; k < views.size(); ++k) {
    const View& v = views[k];
    const ViewInfo& i = info_[k];
    if (!i.is_tag && v.collar) {
      Source& s = sources_[i.target].emplace_back(Source{&v, true, 0, 0});
      s.position = positions[i.target]++;
      s.pose = poses[i.target];
      poses[i.target] += static_cast<int>(i.mutual_headings.size());
    } else if (v.observer_from_object) {
      Source& s = sources_[i.observer].emplace_back(Source{&v, false, 0, 0});
      s.position = positions[i.observer]++;
      s.pose = poses[i.observer]++;
    }
  }
  headings_.resize(n_);
  for (int e = 0; e < n_; ++e) {
    heading_[e] = poses[e];
    headings_[e].resize(positions[e] * observed_by_[e].size());
    at_position_[e].Resize(positions[e], position_slots_[e]);
    at_pose_[e].Resize(poses[e] + positions[e] * static_cast<int>(observed_by_[e].size()),
                       pose_slots_[e]);
  }
  at_pose_[n_].Resize(1 + static_cast<int>(tags_.size()), pose_slots_[n_]);
}

void Search::Reset() {
  state_ = Placement();
  std::fill(placed_.begin(), placed_.end(), 0);
  std::fill(full_.begin(), full_.end(), 0);
  std::fill(state_id_.begin(), state_id_.end(), 0);
  std::fill(dirty_.begin(), dirty_.end(), 1);
  placed_[self_] = full_[self_] = 1;
  pose_[self_] = PoseVec::Zero();
  frame_[self_] = Frame2();
  Stamp(self_);
}

void Search::Stamp(int e) {
  if (!placed_[e]) {
    state_id_[e] = 0;
    return;
  }
  auto& ids = ids_of_[e];
  state_id_[e] =
      ids.try_emplace(KeyOf(pose_[e].data(), 3, full_[e]), static_cast<uint32_t>(ids.size() + 1))
          .first->second;
}

void Search::Place(int e, const PoseVec& pose) {
  placed_[e] = 1;
  pose_[e] = pose;
  frame_[e] = Frame2(pose);
}

void Search::Apply(const Move& m) {
  int e = n_;
  if (m.is_object) {
    state_.object = m.pose;
    Place(n_, m.pose);
  } else {
    state_.robots[m.robot] = m.pose;
    e = static_cast<int>(std::distance(ids_.begin(), std::find(ids_.begin(), ids_.end(), m.robot)));
    Place(e, m.pose);
    full_[e] = m.full;
    if (m.full) {
      state_.heading_free.insert(m.robot);
    } else {
      state_.heading_free.erase(m.robot);
    }
  }
  Stamp(e);
  dirty_[e] = 1;
  for (const int k : linked_[e]) dirty_[k] = 1;
}

void Search::Sites::Resize(int sites, int cells_per_site) {
  width = cells_per_site;
  offset.assign(sites, -1);
  key.resize(sites);
}

Search::Cell* Search::Sites::At(int site, const Key& k) {
  if (offset[site] < 0) {
    offset[site] = static_cast<int32_t>(cells.size());
    key[site] = k;
    cells.resize(cells.size() + width);
  } else if (!(key[site] == k)) {
    key[site] = k;
    std::fill_n(cells.begin() + offset[site], width, Cell());
  }
  return cells.data() + offset[site];
}

double Search::ScoreOf(int e, const PoseVec& pose, bool full, int position, int site,
                       const Frame2* known) {
  Cell* at_position =
      position_slots_[e] > 0 ? at_position_[e].At(position, KeyOf(pose.data(), 2)) : nullptr;
  Cell* at_pose =
      full && pose_slots_[e] > 0 ? at_pose_[e].At(site, KeyOf(pose.data(), 3)) : nullptr;
  // The votes by position take the position alone (Agreement's collar case
  // reads no heading), without a sincos.
  std::optional<Frame2> frame;
  if (known) frame = *known;
  Frame2 at;
  at.x = pose.x();
  at.y = pose.y();
  double sum = 0;
  for (const Slot& slot : slots_[e]) {
    if (slot.by_pose && !full) continue;  // no vote
    Cell& cell = (slot.by_pose ? at_pose : at_position)[slot.index];
    const uint32_t id = state_id_[slot.other];
    if (cell.stamp != id) {
      // A vote when its observer has a full pose and its target is placed.
      double a = 0;
      if (slot.observes ? placed_[slot.other] : full_[slot.other]) {
        const Frame2* f = &at;
        if (slot.by_pose) {
          if (!frame) frame.emplace(pose);
          f = &*frame;
        }
        a = slot.observes ? Agreement(*slot.view, *f, frame_[slot.other], distance_)
                          : Agreement(*slot.view, frame_[slot.other], *f, distance_);
      }
      cell.value = a;
      cell.stamp = id;
    }
    sum += cell.value;
  }
  return sum;
}

void Search::RobotCandidates(int e, bool distinct_positions) {
  candidates_.clear();
  positions_.clear();
  if (placed_[e]) positions_.push_back({pose_[e].head<2>(), 0});
  for (const Source& s : sources_[e]) {
    const View* v = s.view;
    const ViewInfo& i = info_[v - views_.data()];
    if (s.collar) {
      if (!full_[i.observer]) continue;
      const Frame2& o = frame_[i.observer];
      const double theta_o = pose_[i.observer].z();
      positions_.push_back(
          {ComposeWith(o, theta_o, PoseVec(v->collar->x(), v->collar->y(), 0)).head<2>(),
           s.position});
      for (size_t j = 0; j < i.mutual_headings.size(); ++j) {
        candidates_.push_back(
            {ComposeWith(o, theta_o, PoseVec(v->collar->x(), v->collar->y(), i.mutual_headings[j])),
             true, s.position, s.pose + static_cast<int>(j)});
      }
    } else if (placed_[n_]) {
      candidates_.push_back({ComposeWith(frame_[n_], pose_[n_].z(), *i.object_from_observer), true,
                             s.position, s.pose});
    }
  }
  const double held = placed_[e] ? pose_[e].z() : held_[e];
  const int views = static_cast<int>(observed_by_[e].size());
  for (size_t k = 0; k < positions_.size(); ++k) {
    const auto& [p, q] = positions_[k];
    if (distinct_positions &&
        std::any_of(positions_.begin(), positions_.begin() + k, [&](const auto& other) {
          return std::memcmp(p.data(), other.first.data(), sizeof(Eigen::Vector2d)) == 0;
        })) {
      continue;
    }
    candidates_.push_back({PoseVec(p.x(), p.y(), held), false, q, 0});
    for (int r = 0; r < views; ++r) {
      const ViewInfo& i = info_[observed_by_[e][r] - views_.data()];
      // Its heading from the direction to a placed entity it sees (the
      // object through a tag with a pose, a robot through its collar),
      // computed again when the position or that entity changed.
      if (!i.in_observer || !placed_[i.target]) continue;
      Heading& h = headings_[e][q * views + r];
      const Key input = KeyOf(p.data(), 2, state_id_[i.target]);
      if (!h.used || !(h.input == input)) {
        const Eigen::Vector2d to = pose_[i.target].head<2>() - p;
        h.used = true;
        h.input = input;
        h.ok = !(to.norm() < 0.05);
        h.theta = h.ok ? WrapAngle(std::atan2(to.y(), to.x()) - i.azimuth) : 0.0;
        h.frame = Frame2(PoseVec(p.x(), p.y(), h.theta));
      }
      if (!h.ok) continue;
      candidates_.push_back(
          {PoseVec(p.x(), p.y(), h.theta), true, q, heading_[e] + q * views + r, &h.frame});
    }
  }
}

std::optional<Move> Search::Evaluate(int e, std::vector<Move>* all) {
  std::optional<Move> best;
  auto consider = [&](const Move& m) {
    if (!(m.gain > kMinGain)) return;
    if (all) {
      all->push_back(m);
    } else if (!best || m.gain > best->gain || (m.gain == best->gain && m.full && !best->full)) {
      best = m;
    }
  };
  if (e == n_) {
    const double now = placed_[n_] ? ScoreOf(n_, pose_[n_], true, 0, 0, &frame_[n_]) : 0;
    for (size_t k = 0; k < tags_.size(); ++k) {
      const View* v = tags_[k];
      const ViewInfo& i = info_[v - views_.data()];
      if (!v->observer_from_object || !full_[i.observer]) continue;
      const PoseVec c =
          ComposeWith(frame_[i.observer], pose_[i.observer].z(), *v->observer_from_object);
      if (placed_[n_] && SameBits(c, pose_[n_])) continue;  // gains 0
      consider({ScoreOf(n_, c, true, 0, 1 + static_cast<int>(k), nullptr) - now, true, true, 0, c});
    }
    return best;
  }
  const bool was_full = full_[e];
  const double now = placed_[e] ? ScoreOf(e, pose_[e], was_full, 0, 0, &frame_[e]) : 0;
  RobotCandidates(e, !all);
  for (const Candidate& c : candidates_) {
    if (placed_[e] && c.full == was_full && SameBits(c.pose, pose_[e])) continue;  // gains 0
    consider({ScoreOf(e, c.pose, c.full, c.position, c.site, c.frame) - now, c.full, false, ids_[e],
              c.pose});
  }
  return best;
}

std::vector<Move> Search::AllMoves() {
  std::vector<Move> all;
  Evaluate(n_, &all);
  for (int e = 0; e < n_; ++e) {
    if (e != self_) Evaluate(e, &all);
  }
  // The largest gain first; ties to full poses, then to the order found.
  std::stable_sort(all.begin(), all.end(), [](const Move& x, const Move& y) {
    return x.gain != y.gain ? x.gain > y.gain : x.full > y.full;
  });
  return all;
}

double Search::Total(bool* all_agree) {
  double sum = placed_[n_] ? ScoreOf(n_, pose_[n_], true, 0, 0, &frame_[n_]) : 0;
  for (int e = 0; e < n_; ++e) {
    if (e == self_ || !placed_[e]) continue;
    sum += ScoreOf(e, pose_[e], full_[e], 0, 0, &frame_[e]);
  }
  *all_agree = AllAgree();
  return sum;
}

// A wrong first placement can steer every later one into a wrong but
// self-consistent configuration, so the climb starts from each of the first
// moves in turn and keeps the end with the most agreement; an end every
// detection agrees with cannot be beaten by a count. A first move equal to
// an earlier one ends where it did.
Placement Search::Run() {
  Reset();
  const std::vector<Move> first = AllMoves();
  Placement best;
  double best_total = -1;
  for (size_t k = 0; k < first.size() && k < static_cast<size_t>(max_seeds_); ++k) {
    if (std::any_of(first.begin(), first.begin() + k,
                    [&](const Move& m) { return SameMove(m, first[k]); })) {
      continue;
    }
    Reset();
    Apply(first[k]);
    Climb();  // steepest ascent; each move raises the total, so it ends
    bool all_agree = false;
    const double t = Total(&all_agree);
    if (t > best_total) {
      best_total = t;
      best = state_;
    }
    if (all_agree) break;
  }
  return best;
}

bool Search::Load(const Placement& placement) {
  Reset();
  for (const auto& [id, pose] : placement.robots) {
    const auto it = std::find(ids_.begin(), ids_.end(), id);
    if (it == ids_.end()) return false;
    const int e = static_cast<int>(std::distance(ids_.begin(), it));
    if (e == self_) return false;
    Apply({0, placement.heading_free.count(id) > 0, false, id, pose});
  }
  if (placement.object) Apply({0, true, true, 0, *placement.object});
  return true;
}

bool Search::AllAgree() const {
  for (size_t k = 0; k < views_.size(); ++k) {
    const ViewInfo& i = info_[k];
    if (!full_[i.observer] || !placed_[i.target] ||
        !(Agreement(views_[k], frame_[i.observer], frame_[i.target], distance_) > 0)) {
      return false;
    }
  }
  return true;
}

// Each step makes the first of the moves of the largest gain, ties to full
// poses, in the order the search finds them (the object's, then the robots'
// by entity): the first of the entities' own such moves, compared in that
// order. An entity whose votes cannot gain as much as a move already known
// (each adds at most 1; 1e-6 covers the rounding of sums of up to 1000) is
// not the step's move and is left to be evaluated at a later step.
Placement Search::Climb() {
  for (size_t step = 0; step < max_steps_; ++step) {
    double known = kMinGain;
    for (int e = 0; e <= n_; ++e) {
      if (!dirty_[e] && best_[e]) known = std::max(known, best_[e]->gain);
    }
    std::optional<Move> best;
    auto visit = [&](int e) {
      if (dirty_[e]) {
        if (!(MaxGain(e) + 1e-6 >= known)) return;
        best_[e] = Evaluate(e, nullptr);
        dirty_[e] = 0;
        if (best_[e]) known = std::max(known, best_[e]->gain);
      }
      const std::optional<Move>& m = best_[e];
      if (m && (!best || m->gain > best->gain || (m->gain == best->gain && m->full && !best->full)))
        best = m;
    };
    visit(n_);
    for (int e = 0; e < n_; ++e) {
      if (e != self_) visit(e);
    }
    if (!best) break;
    Apply(*best);
  }
  return state_;
}

double Search::MaxGain(int e) {
  int votes = 0;
  for (const Slot& slot : slots_[e])
    votes += slot.observes ? placed_[slot.other] : full_[slot.other];
  const double now = placed_[e] ? ScoreOf(e, pose_[e], e == n_ || full_[e], 0, 0, &frame_[e]) : 0;
  return votes - now;
}

}  // namespace

WarmSeed ClimbFrom(int self_id, const TeamModel& model, const std::vector<View>& views,
                   const EstimatorOptions& options, const Placement& warm) {
  Search search(self_id, model, views, options, nullptr);
  if (!search.Load(warm)) {
    search.Load(Placement());
  } else if (!views.empty() && search.AllAgree()) {
    return {warm, true};
  }
  return {search.Climb(), false};
}

std::vector<View> LocalViews(const TeamModel& model, const std::vector<Bearing>& bearings) {
  std::vector<View> views;
  for (size_t k = 0; k < bearings.size();) {
    View v;
    v.first = &bearings[k];
    while (k + v.count < bearings.size() && v.count < View::kMaxRays &&
           bearings[k + v.count].group == v.first->group) {
      ++v.count;
    }
    k += v.count;
    for (int c = 0; c < v.count; ++c) {
      const Ray ray = RayInFrame(model, v.first[c], PoseVec::Zero());
      v.origin = ray.origin;
      v.direction[c] = ray.direction;
      v.point[c] = PointInTarget(model, v.first[c]);
    }
    const Bearing& b = v.b();
    if (b.kind == Detection::Kind::kCollar) {
      v.collar =
          CollarAxis({v.origin, v.direction[0]}, model.robots.at(b.target).collar_height, b.range);
    } else {
      std::vector<Eigen::Vector2d> in_object, in_observer;
      for (int c = 0; c < v.count; ++c) {
        if (const auto p = AtHeight({v.origin, v.direction[c]}, v.point[c].z())) {
          in_object.push_back(v.point[c].head<2>());
          in_observer.push_back(p->head<2>());
        }
      }
      v.observer_from_object = Procrustes(in_object, in_observer);
    }
    views.push_back(v);
  }
  return views;
}

// Closed-form seeds by local search on agreement: the score of a placement is
// the number of detections whose observer has a full pose and whose target is
// placed that agree with it (Agreement). Each step makes the move that gains the
// most: an entity (robot j or the object) goes to one of its candidate poses,
// built from one detection and the others' current poses: a full observer
// sees j's collar (position only; headings then from each of j's own views of
// a placed entity), both see each other (full relative pose from the two
// bearings' azimuths), j sees the object's tags (full pose); the object from
// every full observer's view of it. Robot i is fixed at the origin. Each move
// strictly raises the total agreement, so the search ends; it places the best
// supported entity first and later moves a seed that an early wrong detection
// misled, once every detection can vote. Ties go to full poses.
Placement Seed(int self_id, const TeamModel& model, const std::vector<View>& views,
               const EstimatorOptions& options, const TeamEstimate* previous) {
  return Search(self_id, model, views, options, previous).Run();
}

}  // namespace corral::estimation_internal
