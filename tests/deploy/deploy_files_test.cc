// The deployment files checked against what they describe: every YAML file
// parses, the Dockerfile, compose and Kubernetes files name only flags and
// ports the real `trajopt-server --help` prints, the Prometheus config and
// the dashboard's queries pass promtool and use metric names the server
// exports, and the image installs exactly the packages whose libraries the
// binaries load.

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>

#include "tests/server/server_process.h"
#include "tests/support/shared_data.h"

namespace trajopt::testing {
namespace {

namespace fs = std::filesystem;

std::string DeployDir() { return SourceDir() + "/deploy"; }

std::string ReadFile(const std::string& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// One option of `trajopt-server --help`: "--listen TEXT=127.0.0.1:50051
// (Env:TRAJOPT_LISTEN)".
struct HelpOption {
  std::string default_value;  // "" when the help shows none
  std::string env;
};

std::map<std::string, HelpOption> ServerHelp() {
  auto [code, output] = RunCommand(BinDir() + "/trajopt-server --help");
  EXPECT_EQ(code, 0) << output;
  std::map<std::string, HelpOption> options;
  static const std::regex line(
      R"(^\s+(?:-\w,)?(--[a-z][a-z-]*)(?:\s+[A-Z]+(?::\{[^}]*\})?(?:=(\S+))?)?(?:\s+\.\.\.)?(?:\s+\(Env:(\w+)\))?)");
  std::istringstream lines(output);
  for (std::string text; std::getline(lines, text);) {
    std::smatch match;
    if (std::regex_search(text, match, line)) options[match[1]] = {match[2], match[3]};
  }
  return options;
}

// "host:port" -> port; -1 when there is none.
int PortOf(const std::string& address) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos) return -1;
  try {
    return std::stoi(address.substr(colon + 1));
  } catch (const std::exception&) {
    return -1;
  }
}

// "--flag=value" arguments as flag -> values, each checked against the help.
std::multimap<std::string, std::string> CheckedFlags(const std::vector<std::string>& args,
                                                     const std::map<std::string, HelpOption>& help,
                                                     const std::string& where) {
  std::multimap<std::string, std::string> flags;
  for (const std::string& arg : args) {
    const size_t equals = arg.find('=');
    EXPECT_TRUE(arg.starts_with("--") && equals != std::string::npos)
        << where << ": '" << arg << "' is not --flag=value";
    if (equals == std::string::npos) continue;
    const std::string name = arg.substr(0, equals);
    EXPECT_TRUE(help.contains(name)) << where << ": " << name << " is not a trajopt-server flag";
    flags.emplace(name, arg.substr(equals + 1));
  }
  return flags;
}

std::vector<std::string> Strings(const YAML::Node& sequence) {
  std::vector<std::string> out;
  for (const YAML::Node& item : sequence) out.push_back(item.as<std::string>());
  return out;
}

// The documents of every k8s manifest, by kind.
std::map<std::string, YAML::Node> KubernetesByKind() {
  std::map<std::string, YAML::Node> by_kind;
  for (const auto& entry : fs::directory_iterator(DeployDir() + "/k8s")) {
    if (entry.path().filename() == "kustomization.yaml") continue;
    for (const YAML::Node& doc : YAML::LoadAllFromFile(entry.path().string())) {
      const std::string kind = doc["kind"].as<std::string>();
      EXPECT_FALSE(by_kind.contains(kind)) << "two " << kind << " documents";
      by_kind[kind] = doc;
    }
  }
  return by_kind;
}

TEST(DeployFiles, EveryYamlFileUnderDeployParses) {
  int files = 0;
  int documents = 0;
  for (const auto& entry : fs::recursive_directory_iterator(DeployDir())) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".yaml" && ext != ".yml") continue;
    ++files;
    try {
      for (const YAML::Node& doc : YAML::LoadAllFromFile(entry.path().string())) {
        EXPECT_TRUE(doc.IsMap()) << entry.path() << ": a document is not a mapping";
        ++documents;
      }
    } catch (const YAML::Exception& e) {
      ADD_FAILURE() << entry.path() << ": " << e.what();
    }
  }
  // compose, prometheus, 2 Grafana provisioning files, 7 k8s files.
  EXPECT_GE(files, 11);
  EXPECT_GE(documents, files);
  // Everything the kustomization lists exists.
  const YAML::Node kustomization = YAML::LoadFile(DeployDir() + "/k8s/kustomization.yaml");
  for (const std::string& resource : Strings(kustomization["resources"])) {
    EXPECT_TRUE(fs::exists(DeployDir() + "/k8s/" + resource)) << resource;
  }
}

TEST(DeployFiles, TheServerHelpListsTheFlagsTheseTestsRelyOn) {
  const auto help = ServerHelp();
  for (const char* flag :
       {"--listen", "--metrics-listen", "--workers", "--queue-depth", "--max-message-bytes",
        "--drain-grace-s", "--log-level", "--log-format", "--model-dir"}) {
    ASSERT_TRUE(help.contains(flag)) << flag;
    EXPECT_FALSE(help.at(flag).env.empty()) << flag << " has no environment variable";
  }
  EXPECT_EQ(PortOf(help.at("--listen").default_value), 50051);
  EXPECT_EQ(PortOf(help.at("--metrics-listen").default_value), 9464);
}

TEST(DeployFiles, DockerfileUsesTheServerFlagsPortsAndAHealthCheckThatWorks) {
  const auto help = ServerHelp();
  const std::string dockerfile = ReadFile(SourceDir() + "/Dockerfile");
  std::smatch match;
  ASSERT_TRUE(std::regex_search(dockerfile, match, std::regex(R"(\nCMD (\[.*\]))")));
  std::vector<std::string> cmd = nlohmann::json::parse(match[1].str());
  const auto flags = CheckedFlags(cmd, help, "Dockerfile CMD");
  ASSERT_TRUE(flags.contains("--listen") && flags.contains("--metrics-listen"));
  const std::string listen = flags.find("--listen")->second;
  EXPECT_TRUE(listen.starts_with("0.0.0.0:")) << "the container must listen on every interface";
  const int grpc_port = PortOf(listen);
  const int metrics_port = PortOf(flags.find("--metrics-listen")->second);
  EXPECT_EQ(grpc_port, PortOf(help.at("--listen").default_value));
  EXPECT_EQ(metrics_port, PortOf(help.at("--metrics-listen").default_value));
  ASSERT_TRUE(std::regex_search(dockerfile, match, std::regex(R"(\nEXPOSE (\d+) (\d+))")));
  EXPECT_EQ(std::stoi(match[1]), grpc_port);
  EXPECT_EQ(std::stoi(match[2]), metrics_port);
  ASSERT_TRUE(
      std::regex_search(dockerfile, match, std::regex(R"(HEALTHCHECK[^\n]*\\\n\s*CMD (\[.*\]))")));
  std::vector<std::string> health = nlohmann::json::parse(match[1].str());
  ASSERT_GE(health.size(), 3u);
  EXPECT_EQ(health[1], "--server");
  EXPECT_EQ(health[2], fmt::format("127.0.0.1:{}", grpc_port));
  EXPECT_EQ(health.back(), "health");
  EXPECT_EQ(health[0], "/opt/trajopt/bin/trajopt");

  // The same command, with this build's CLI and a live server's port: exit
  // 0 while it serves, non-zero once it is gone (Docker's healthy/unhealthy).
  auto health_command = [&](int port) {
    std::string command = BinDir() + "/trajopt";
    for (size_t i = 1; i < health.size(); ++i) {
      command += ' ';
      command += i == 2 ? fmt::format("127.0.0.1:{}", port) : health[i];
    }
    return RunCommand(command);
  };
  int port = 0;
  {
    ServerProcess server;
    ASSERT_TRUE(server.ready()) << server.logs();
    port = server.grpc_port();
    auto [code, output] = health_command(port);
    EXPECT_EQ(code, 0) << output;
    EXPECT_NE(output.find("SERVING"), std::string::npos) << output;
  }
  auto [code, output] = health_command(port);
  EXPECT_NE(code, 0) << output;
  EXPECT_NE(dockerfile.find("\nUSER 10001"), std::string::npos) << "runs as root";
  EXPECT_NE(dockerfile.find("bash deploy/install-deps.sh"), std::string::npos);
  EXPECT_NE(dockerfile.find("-DTRAJOPT_BUILD_TESTS=OFF -DTRAJOPT_BUILD_BENCH=OFF"),
            std::string::npos);
}

TEST(DeployFiles, ComposeNamesTheServerFlagsPortsAndModelVolume) {
  const auto help = ServerHelp();
  const YAML::Node compose = YAML::LoadFile(DeployDir() + "/compose/compose.yaml");
  const YAML::Node server = compose["services"]["trajopt-server"];
  ASSERT_TRUE(server.IsMap());
  const auto flags = CheckedFlags(Strings(server["command"]), help, "compose command");
  ASSERT_TRUE(flags.contains("--listen") && flags.contains("--metrics-listen") &&
              flags.contains("--drain-grace-s"));
  // TLS and tokens from compose secrets, and the HEALTHCHECK's CA with them.
  std::set<std::string> secrets;
  for (const std::string& secret : Strings(server["secrets"])) secrets.insert(secret);
  for (const char* flag : {"--tls-cert", "--tls-key", "--tokens"}) {
    ASSERT_TRUE(flags.contains(flag)) << flag;
    const std::string path = flags.find(flag)->second;
    ASSERT_TRUE(path.starts_with("/run/secrets/")) << flag << "=" << path;
    EXPECT_TRUE(secrets.contains(path.substr(13))) << flag << "=" << path;
    EXPECT_TRUE(compose["secrets"][path.substr(13)]["file"].IsDefined()) << path;
  }
  const std::string ca = server["environment"]["TRAJOPT_TLS_CA"].as<std::string>();
  EXPECT_TRUE(secrets.contains(ca.substr(std::string("/run/secrets/").size()))) << ca;
  const int grpc_port = PortOf(flags.find("--listen")->second);
  const int metrics_port = PortOf(flags.find("--metrics-listen")->second);
  EXPECT_EQ(grpc_port, PortOf(help.at("--listen").default_value));
  EXPECT_EQ(metrics_port, PortOf(help.at("--metrics-listen").default_value));
  std::set<int> published;
  for (const std::string& mapping : Strings(server["ports"])) published.insert(PortOf(mapping));
  EXPECT_EQ(published, (std::set<int>{grpc_port, metrics_port}));

  // Every --model-dir outside the image is a mounted volume.
  std::set<std::string> mounts;
  for (const std::string& volume : Strings(server["volumes"])) {
    const size_t colon = volume.find(':');
    mounts.insert(volume.substr(colon + 1, volume.find(':', colon + 1) - colon - 1));
  }
  for (auto [it, end] = flags.equal_range("--model-dir"); it != end; ++it) {
    if (it->second.starts_with("/opt/trajopt/")) continue;
    EXPECT_TRUE(mounts.contains(it->second)) << "--model-dir=" << it->second << " is not mounted";
  }
  // `docker compose down` waits longer than the drain.
  const std::string grace = server["stop_grace_period"].as<std::string>();
  ASSERT_TRUE(grace.ends_with("s"));
  EXPECT_GT(std::stod(grace.substr(0, grace.size() - 1)),
            std::stod(flags.find("--drain-grace-s")->second));

  // Prometheus scrapes that port on that service.
  const YAML::Node prometheus = YAML::LoadFile(DeployDir() + "/compose/prometheus.yml");
  const YAML::Node targets = prometheus["scrape_configs"][0]["static_configs"][0]["targets"];
  EXPECT_EQ(targets[0].as<std::string>(), fmt::format("trajopt-server:{}", metrics_port));
}

TEST(DeployFiles, KubernetesManifestsNameTheServerFlagsPortsProbesAndGracePeriod) {
  const auto help = ServerHelp();
  auto kinds = KubernetesByKind();
  for (const char* kind : {"Deployment", "Service", "ConfigMap", "HorizontalPodAutoscaler",
                           "PodDisruptionBudget", "PersistentVolumeClaim"}) {
    ASSERT_TRUE(kinds.contains(kind)) << kind;
  }
  const YAML::Node pod = kinds["Deployment"]["spec"]["template"]["spec"];
  const YAML::Node container = pod["containers"][0];
  const auto flags = CheckedFlags(Strings(container["args"]), help, "Deployment args");
  ASSERT_TRUE(flags.contains("--listen") && flags.contains("--metrics-listen"));
  const int grpc_port = PortOf(flags.find("--listen")->second);
  const int metrics_port = PortOf(flags.find("--metrics-listen")->second);
  EXPECT_EQ(grpc_port, PortOf(help.at("--listen").default_value));
  EXPECT_EQ(metrics_port, PortOf(help.at("--metrics-listen").default_value));

  std::map<std::string, int> container_ports;
  for (const YAML::Node& port : container["ports"]) {
    container_ports[port["name"].as<std::string>()] = port["containerPort"].as<int>();
  }
  EXPECT_EQ(container_ports,
            (std::map<std::string, int>{{"grpc", grpc_port}, {"metrics", metrics_port}}));
  // The probes ask health through the CLI over TLS (the kubelet's gRPC
  // probes cannot), trusting a CA file the pod mounts.
  std::set<std::string> mounted;
  for (const YAML::Node& mount : container["volumeMounts"]) {
    mounted.insert(mount["mountPath"].as<std::string>());
  }
  const auto is_mounted = [&](const std::string& path) {
    return mounted.contains(fs::path(path).parent_path().string());
  };
  for (const char* probe : {"startupProbe", "readinessProbe", "livenessProbe"}) {
    const std::vector<std::string> command = Strings(container[probe]["exec"]["command"]);
    ASSERT_GE(command.size(), 4u) << probe;
    EXPECT_EQ(command[0], "/opt/trajopt/bin/trajopt") << probe;
    EXPECT_EQ(command[1], "--server") << probe;
    EXPECT_EQ(command[2], fmt::format("127.0.0.1:{}", grpc_port)) << probe;
    EXPECT_EQ(command.back(), "health") << probe;
    const auto ca = std::find(command.begin(), command.end(), "--tls-ca");
    ASSERT_NE(ca, command.end()) << probe;
    EXPECT_TRUE(is_mounted(*std::next(ca))) << probe << ": " << *std::next(ca);
  }
  // TLS and tokens, from mounted Secrets.
  for (const char* flag : {"--tls-cert", "--tls-key", "--tokens"}) {
    ASSERT_TRUE(flags.contains(flag)) << flag;
    EXPECT_TRUE(is_mounted(flags.find(flag)->second)) << flag;
  }
  int secrets = 0;
  for (const YAML::Node& volume : pod["volumes"]) secrets += volume["secret"].IsDefined();
  EXPECT_EQ(secrets, 2);
  EXPECT_TRUE(container["resources"]["requests"]["cpu"].IsDefined());
  EXPECT_TRUE(container["resources"]["limits"]["memory"].IsDefined());
  EXPECT_TRUE(pod["securityContext"]["runAsNonRoot"].as<bool>());

  // The ConfigMap holds environment variables the server reads.
  const YAML::Node config = kinds["ConfigMap"];
  EXPECT_EQ(container["envFrom"][0]["configMapRef"]["name"].as<std::string>(),
            config["metadata"]["name"].as<std::string>());
  std::set<std::string> env_names;
  for (const auto& [flag, option] : help) env_names.insert(option.env);
  std::map<std::string, std::string> env;
  for (const auto& item : config["data"]) {
    const std::string key = item.first.as<std::string>();
    EXPECT_TRUE(env_names.contains(key)) << key << " is not an environment variable of the server";
    env[key] = item.second.as<std::string>();
  }
  // The kubelet's SIGKILL comes after the preStop sleep and the whole drain.
  ASSERT_TRUE(env.contains("TRAJOPT_DRAIN_GRACE_S"));
  const std::vector<std::string> pre_stop =
      Strings(container["lifecycle"]["preStop"]["exec"]["command"]);
  ASSERT_EQ(pre_stop.size(), 2u);
  EXPECT_EQ(pre_stop[0], "sleep");
  EXPECT_GT(pod["terminationGracePeriodSeconds"].as<double>(),
            std::stod(pre_stop[1]) + std::stod(env["TRAJOPT_DRAIN_GRACE_S"]));
  // One worker per CPU of the limit.
  EXPECT_EQ(env["TRAJOPT_WORKERS"], container["resources"]["limits"]["cpu"].as<std::string>());

  // The models volume is mounted where a --model-dir points.
  std::set<std::string> model_dirs;
  for (auto [it, end] = flags.equal_range("--model-dir"); it != end; ++it) {
    model_dirs.insert(it->second);
  }
  const YAML::Node mount = container["volumeMounts"][0];
  EXPECT_TRUE(model_dirs.contains(mount["mountPath"].as<std::string>()));
  EXPECT_EQ(pod["volumes"][0]["persistentVolumeClaim"]["claimName"].as<std::string>(),
            kinds["PersistentVolumeClaim"]["metadata"]["name"].as<std::string>());

  // Headless, on the container's named ports.
  const YAML::Node service = kinds["Service"]["spec"];
  EXPECT_EQ(service["clusterIP"].as<std::string>(), "None");
  std::map<std::string, int> service_ports;
  for (const YAML::Node& port : service["ports"]) {
    EXPECT_EQ(port["targetPort"].as<std::string>(), port["name"].as<std::string>());
    service_ports[port["name"].as<std::string>()] = port["port"].as<int>();
  }
  EXPECT_EQ(service_ports, container_ports);

  // Everything selects the Deployment's pods.
  const YAML::Node labels = kinds["Deployment"]["spec"]["template"]["metadata"]["labels"];
  for (const auto& item : service["selector"]) {
    EXPECT_EQ(labels[item.first.as<std::string>()].as<std::string>(),
              item.second.as<std::string>());
  }
  for (const auto& item : kinds["PodDisruptionBudget"]["spec"]["selector"]["matchLabels"]) {
    EXPECT_EQ(labels[item.first.as<std::string>()].as<std::string>(),
              item.second.as<std::string>());
  }
  EXPECT_EQ(kinds["HorizontalPodAutoscaler"]["spec"]["scaleTargetRef"]["name"].as<std::string>(),
            kinds["Deployment"]["metadata"]["name"].as<std::string>());
}

TEST(DeployFiles, PromtoolAcceptsThePrometheusConfig) {
  auto [code, output] =
      RunCommand("promtool check config " + DeployDir() + "/compose/prometheus.yml");
  EXPECT_EQ(code, 0) << output;
}

// Metric names from the live exposition of a real server ("# TYPE" lines;
// histograms also as _bucket, _sum and _count).
std::set<std::string> ExportedMetricNames() {
  ServerProcess server;
  EXPECT_TRUE(server.ready()) << server.logs();
  const std::string metrics = HttpGet(server.metrics_port(), "/metrics");
  std::set<std::string> names;
  static const std::regex type(R"(^# TYPE (\w+) (\w+))");
  std::istringstream lines(metrics);
  for (std::string line; std::getline(lines, line);) {
    std::smatch match;
    if (!std::regex_search(line, match, type)) continue;
    names.insert(match[1]);
    if (match[2] == "histogram") {
      for (const char* suffix : {"_bucket", "_sum", "_count"})
        names.insert(match[1].str() + suffix);
    }
  }
  return names;
}

TEST(DeployFiles, GrafanaDashboardQueriesAreValidPromqlOverMetricsTheServerExports) {
  const nlohmann::json dashboard =
      nlohmann::json::parse(ReadFile(DeployDir() + "/compose/grafana/dashboards/trajopt.json"));
  const YAML::Node datasources =
      YAML::LoadFile(DeployDir() + "/compose/grafana/provisioning/datasources/prometheus.yaml");
  const std::string uid = datasources["datasources"][0]["uid"].as<std::string>();

  const std::set<std::string> exported = ExportedMetricNames();
  ASSERT_TRUE(exported.contains("trajopt_plan_duration_seconds_bucket"));
  std::vector<std::string> expressions;
  std::set<std::string> titles;
  for (const nlohmann::json& panel : dashboard["panels"]) {
    titles.insert(panel["title"]);
    EXPECT_EQ(panel["datasource"]["uid"], uid) << panel["title"];
    for (const nlohmann::json& target : panel["targets"]) {
      const std::string expr = target["expr"];
      expressions.push_back(expr);
      static const std::regex metric(R"(\b(?:trajopt|process)_\w+)");
      for (auto it = std::sregex_iterator(expr.begin(), expr.end(), metric);
           it != std::sregex_iterator(); ++it) {
        EXPECT_TRUE(exported.contains(it->str()))
            << panel["title"] << ": " << it->str() << " is not exported by trajopt-server";
      }
    }
  }
  for (const char* title : {"Plan rate", "Plan duration p50 / p95", "Queue depth", "Busy workers",
                            "Error rate by code"}) {
    EXPECT_TRUE(titles.contains(title)) << title;
  }
  // promtool parses every expression as a recording rule.
  YAML::Emitter rules;
  rules << YAML::BeginMap << YAML::Key << "groups" << YAML::Value << YAML::BeginSeq
        << YAML::BeginMap << YAML::Key << "name" << YAML::Value << "dashboard" << YAML::Key
        << "rules" << YAML::Value << YAML::BeginSeq;
  for (size_t i = 0; i < expressions.size(); ++i) {
    rules << YAML::BeginMap << YAML::Key << "record" << YAML::Value
          << fmt::format("dashboard:expr_{}", i) << YAML::Key << "expr" << YAML::Value
          << expressions[i] << YAML::EndMap;
  }
  rules << YAML::EndSeq << YAML::EndMap << YAML::EndSeq << YAML::EndMap;
  const std::string path =
      ::testing::TempDir() + "/trajopt-dashboard-rules-" + std::to_string(getpid()) + ".yml";
  std::ofstream(path) << rules.c_str();
  auto [code, output] = RunCommand("promtool check rules " + path);
  fs::remove(path);
  EXPECT_EQ(code, 0) << output;
  EXPECT_NE(output.find(fmt::format("{} rules found", expressions.size())), std::string::npos)
      << output;
}

// The Debian packages that own the shared libraries `ldd` resolved, in one
// dpkg call. Debian 12 is usr-merged: dpkg may know a file under /lib or
// /usr/lib, so both spellings are asked (the other one fails quietly).
std::set<std::string> OwningPackages(const std::set<std::string>& libraries) {
  std::string command = "dpkg -S";
  for (const std::string& library : libraries) {
    const std::string other = library.starts_with("/usr/") ? library.substr(4) : "/usr" + library;
    command += " " + library + " " + other;
  }
  auto [code, output] = RunCommand(command + " 2>/dev/null");
  std::map<std::string, std::string> owner;  // path -> package
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    const size_t separator = line.find(": ");
    if (separator == std::string::npos) continue;
    const std::string package = line.substr(0, line.find(':'));
    const std::string path = line.substr(separator + 2);
    owner[path] = package;
    owner[path.starts_with("/usr/") ? path.substr(4) : "/usr" + path] = package;
  }
  std::set<std::string> packages;
  for (const std::string& library : libraries) {
    auto it = owner.find(library);
    if (it == owner.end()) {
      ADD_FAILURE() << "no package owns " << library;
    } else {
      packages.insert(it->second);
    }
  }
  return packages;
}

TEST(DeployFiles, DockerRuntimeStageInstallsExactlyThePackagesWhoseLibrariesTheBinariesLoad) {
  std::set<std::string> libraries;
  for (const char* binary : {"trajopt-server", "trajopt"}) {
    auto [code, output] = RunCommand("ldd " + BinDir() + "/" + binary);
    ASSERT_EQ(code, 0) << output;
    static const std::regex resolved(R"(=> (/\S+))");
    // The image is built without sanitizers; a sanitizer test build links
    // their runtimes, which the image must not carry.
    static const std::regex sanitizer_runtime(R"(/lib(asan|ubsan|lsan|tsan)\.so)");
    for (auto it = std::sregex_iterator(output.begin(), output.end(), resolved);
         it != std::sregex_iterator(); ++it) {
      const std::string library = (*it)[1];
      if (!std::regex_search(library, sanitizer_runtime)) libraries.insert(library);
    }
  }
  const std::set<std::string> needed = OwningPackages(libraries);
  const std::string dockerfile = ReadFile(SourceDir() + "/Dockerfile");
  const size_t runtime = dockerfile.find("AS runtime");
  ASSERT_NE(runtime, std::string::npos);
  std::smatch match;
  const std::string stage = dockerfile.substr(runtime);
  ASSERT_TRUE(std::regex_search(
      stage, match, std::regex(R"(apt-get install -y --no-install-recommends([^&]*)&&)")));
  std::set<std::string> listed;
  std::istringstream words(match[1].str());
  for (std::string word; words >> word;) {
    if (word != "\\") listed.insert(word);
  }
  EXPECT_EQ(listed, needed);
}

}  // namespace
}  // namespace trajopt::testing
