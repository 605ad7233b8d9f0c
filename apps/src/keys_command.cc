// `corral keys`: a team's DDS Security credentials from its team file.
#include <set>

#include "corral/apps/commands.h"
#include "corral/net/credentials.h"
#include "corral/net/security.h"
#include "corral/scene/team.h"

namespace corral {

int RunKeys(const KeysCommand& command, std::ostream& out, std::ostream& err) {
  // Every robot of every document: a scenario file may hold several teams.
  const std::vector<TeamDocument> teams = LoadTeams(command.team);
  std::set<int> ids;
  for (const TeamDocument& t : teams) {
    if (!t.team) {
      err << t.error->Message() << "\n";
      return kExitRefused;
    }
    for (const Robot& r : t.team->scene.robots) ids.insert(r.id);
  }
  if (ids.empty()) {
    err << command.team.string() << ": no robots\n";
    return kExitRefused;
  }
  net::TeamCredentialsOptions options;
  options.robots.assign(ids.begin(), ids.end());
  options.days = command.days;
  std::string error;
  if (!options.IsValid(&error)) {
    err << command.team.string() << ": " << error << "\n";
    return kExitRefused;
  }
  std::error_code ec;
  if (std::filesystem::exists(std::filesystem::symlink_status(command.out, ec)) && !command.force) {
    err << command.out.string() << ": exists; pass --force to replace it\n";
    return kExitRefused;
  }
  if (!net::WriteTeamCredentials(command.out, options, command.force, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  out << command.out.string() << ": team CA, governance and " << ids.size() << " robot"
      << (ids.size() == 1 ? "" : "s") << " (";
  for (auto it = ids.begin(); it != ids.end(); ++it) {
    out << (it == ids.begin() ? "" : ", ") << net::RobotIdentity(*it);
  }
  out << "), " << net::kWorldIdentity << " and " << net::kMonitorIdentity << ", valid "
      << command.days << " days on domains " << net::kSecureDomainMin << "-"
      << net::kSecureDomainMax
      << "; robot N needs ca.pem, governance.p7s and robotN/, and ca_key.pem stays off the "
         "robots\n";
  return kExitOk;
}

}  // namespace corral
