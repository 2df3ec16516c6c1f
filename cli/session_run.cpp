// `flarerig session run`: asks each prompt's question while the daemon's events keep printing — one poll()
// on stdin and the event socket — so a verdict shows the moment it is known, not after the next answer.
#include "cli/session_run.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include "cli/commands.h"
#include "cli/operator_print.h"
#include "cli/stdin_lines.h"

namespace flarerig::cli {
namespace {

constexpr int kFollowMs = 5000;  // at the end: how long to wait for the events of what already happened

// The same state and the same pending prompt (a status reply and a state event compare alike).
bool same_prompt(const nlohmann::json& a, const nlohmann::json& b) {
  return a.value("state", "") == b.value("state", "") &&
         a.value("prompt", nlohmann::json()) == b.value("prompt", nlohmann::json());
}

class SessionRun {
 public:
  SessionRun(DaemonClient& client, DaemonClient& events) : client_(client), events_(events) {}
  int run(nlohmann::json status);

 private:
  enum class Outcome { Answered, InputEnded, PromptChanged };
  bool handle(const nlohmann::json& event);
  Result<bool> drain();
  Status refresh();
  Result<Outcome> ask(const std::string& question, const std::vector<std::string>& allowed, std::string& answer,
                      const std::string& enter = "");
  Result<Outcome> answer_prompt();
  Status follow_to_current_state();
  int leave();

  DaemonClient& client_;
  DaemonClient& events_;
  StdinLines input_;
  nlohmann::json status_, last_state_event_;
  std::string open_question_;  // printed and not answered yet: printed again below an event line
  const bool input_is_terminal_ = ::isatty(STDIN_FILENO) != 0;
};

// Prints a shot (or a pause request) right away; returns true for a state event, which it remembers.
bool SessionRun::handle(const nlohmann::json& e) {
  const std::string kind = e.value("event", "");
  if (kind == "state") {
    last_state_event_ = e;
    return true;
  }
  if (kind != "shot" && kind != "pause_requested") return false;
  if (!open_question_.empty()) std::printf("\n");
  if (kind == "shot")
    print_shot(e["shot"]);
  else
    std::printf("  pause requested: pauses when this series is done\n");
  if (!open_question_.empty()) std::printf("%s", open_question_.c_str());
  std::fflush(stdout);
  return false;
}

// Handles every event already sent; true if a state event was among them.
Result<bool> SessionRun::drain() {
  bool state_changed = false;
  for (;;) {
    auto e = events_.next_event(0);
    if (!e) {
      if (e.error().code == ErrorCode::Timeout) return state_changed;
      return std::unexpected(e.error());
    }
    state_changed = handle(*e) || state_changed;
  }
}

Status SessionRun::refresh() {
  auto s = client_.call("status");  // events may lag behind; the status is the daemon's truth
  if (!s) return std::unexpected(s.error());
  status_ = *s;
  return {};
}

// Asks until the answer is one of `allowed` (any answer when empty; "" picks `enter`, else allowed[0]).
// Events keep printing meanwhile; if one shows the prompt was answered elsewhere or went away, the question
// is dropped.
Result<SessionRun::Outcome> SessionRun::ask(const std::string& question, const std::vector<std::string>& allowed,
                                            std::string& answer, const std::string& enter) {
  open_question_ = question;
  std::printf("%s", question.c_str());
  std::fflush(stdout);
  for (;;) {
    if (auto line = input_.take()) {
      if (!input_is_terminal_) std::printf("%s\n", line->c_str());  // a terminal echoes what is typed; a pipe does not
      if (line->empty() && !allowed.empty()) *line = enter.empty() ? allowed.front() : enter;
      if (allowed.empty() || std::find(allowed.begin(), allowed.end(), *line) != allowed.end()) {
        open_question_.clear();
        answer = *line;
        return Outcome::Answered;
      }
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      std::printf("  '%s' is not one of: %s\n%s", line->c_str(), list.c_str(), question.c_str());
      std::fflush(stdout);
      continue;
    }
    if (input_.exhausted()) {
      std::printf("\n");
      open_question_.clear();
      return Outcome::InputEnded;
    }
    if (!events_.has_buffered_line()) {
      pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {events_.fd(), POLLIN, 0}};
      if (::poll(fds, 2, -1) < 0) {
        if (errno == EINTR) continue;
        return fail(ErrorCode::Io, std::string("poll: ") + std::strerror(errno));
      }
      if (fds[0].revents != 0) input_.fill();  // POLLIN, POLLHUP or POLLNVAL: read tells which
      if (fds[1].revents == 0) continue;
    }
    auto changed = drain();
    if (!changed) return std::unexpected(changed.error());
    if (!*changed) continue;
    const nlohmann::json asked = status_;
    if (auto s = refresh(); !s) return std::unexpected(s.error());
    if (!same_prompt(asked, status_)) {
      std::printf("\n  (the daemon moved on: %s)\n", status_.value("state", "?").c_str());
      open_question_.clear();
      return Outcome::PromptChanged;
    }
  }
}

// "regt, skip or retake [regt]: " — the prompt's own answers in its order, its recommendation in brackets.
std::string choice_question(const std::vector<std::string>& options, const std::string& enter) {
  std::string q = "  ";
  for (std::size_t i = 0; i < options.size(); ++i)
    q += (i == 0 ? "" : i + 1 == options.size() ? " or " : ", ") + options[i];
  return q + " [" + enter + "]: ";
}

// The pending prompt's questions, then the request that answers it. What Enter picks is what the prompt
// recommends (its "default", or the kind of the degradation it asks to apply again).
Result<SessionRun::Outcome> SessionRun::answer_prompt() {
  const nlohmann::json& prompt = status_["prompt"];
  const std::string kind = prompt.value("kind", "");
  std::string a, b;
  Result<nlohmann::json> reply = nlohmann::json();
  auto asked = [&](const std::string& q, const std::vector<std::string>& allowed, std::string& out,
                   const std::string& enter = "") -> Result<bool> {
    auto o = ask(q, allowed, out, enter);
    if (!o) return std::unexpected(o.error());
    return *o == Outcome::Answered;
  };
  Result<bool> ok = true;
  if (kind == "degrade") {
    const std::string enter = prompt.value("degradation", "oil");
    if ((ok = asked("  degradation kind (oil, dust, fingerprint, scratch, other) [" + enter + "]: ",
                    {"oil", "dust", "fingerprint", "scratch", "other"}, a, enter)) &&
        *ok && (ok = asked(prompt.value("again", false) ? "  note (this application): " : "  note: ", {}, b)) && *ok)
      reply = client_.call("confirm", {{"degradation", a}, {"note", b}});
  } else if (kind == "rejected" || kind == "undetermined") {
    std::vector<std::string> options;
    for (const auto& o : prompt.value("options", nlohmann::json::array()))
      if (o.is_string() && (o == "retake" || o == "skip" || o == "regt")) options.push_back(o.get<std::string>());
    if (options.empty()) options = {"retake", "skip", "regt"};
    const std::string enter = prompt.value("default", options.front());
    if ((ok = asked(choice_question(options, enter), options, a, enter)) && *ok) reply = client_.call(a);
  } else if (kind == "fault" || kind == "paused") {
    if ((ok = asked("  Enter to resume, or type abort: ", {"resume", "abort"}, a)) && *ok) {
      if (a == "resume")
        reply = client_.call("resume");
      else if ((ok = asked("  reason: ", {}, b)) && *ok)
        reply = client_.call("abort", {{"reason", b}});
    }
  } else if ((ok = asked("  Enter when done: ", {}, a)) && *ok) {
    reply = client_.call("confirm");
  }
  if (!ok) return std::unexpected(ok.error());
  if (!*ok) return input_.exhausted() ? Outcome::InputEnded : Outcome::PromptChanged;
  if (reply) {
    status_ = *reply;
    return Outcome::Answered;
  }
  std::fprintf(stderr, "flarerig: %s\n", reply.error().message.c_str());
  if (auto s = refresh(); !s) return std::unexpected(s.error());
  return Outcome::Answered;
}

// Handles events until the one that reports the state in status_, so every shot before it is printed.
Status SessionRun::follow_to_current_state() {
  for (int waited = 0; !same_prompt(last_state_event_, status_) && waited < kFollowMs; waited += 100) {
    auto e = events_.next_event(100);
    if (!e && e.error().code != ErrorCode::Timeout) return std::unexpected(e.error());
    if (e) handle(*e);
  }
  return {};
}

int SessionRun::leave() {
  if (auto s = follow_to_current_state(); !s) return report_error(s.error());
  std::printf(
      "no more answers: leaving at this prompt; flarerigd keeps the session (flarerig session run --attach goes on)\n");
  return 0;
}

int SessionRun::run(nlohmann::json status) {
  status_ = std::move(status);
  std::printf(
      "flarerig session run: Enter answers the prompt; Ctrl-D or Ctrl-C leaves (the daemon keeps the session).\n");
  std::fflush(stdout);
  for (;;) {
    auto changed = drain();
    if (!changed) return report_error(changed.error());
    if (*changed)
      if (auto s = refresh(); !s) return report_error(s.error());
    const std::string state = status_.value("state", "");
    if (state == "done" || state == "aborted") {
      if (auto s = follow_to_current_state(); !s) return report_error(s.error());
      print_status(status_, false);
      return 0;
    }
    if (state == "idle") {
      print_status(status_, false);
      return report_error(
          {ErrorCode::BadInput, "no session is open on flarerigd: start one with session run --operator NAME", false});
    }
    if (state == "awaiting_operator" || state == "suspended" || state == "paused") {
      if (input_.exhausted()) return leave();
      print_status(status_, false);
      auto outcome = answer_prompt();
      if (!outcome) return report_error(outcome.error());
      if (*outcome == Outcome::InputEnded) return leave();
      continue;
    }
    auto e = events_.next_event(-1);  // running: the shots until the daemon needs us again
    if (!e) return report_error(e.error());
    if (handle(*e))
      if (auto s = refresh(); !s) return report_error(s.error());
  }
}

}  // namespace

// Ctrl-C leaves the operator loop, not the session: flarerigd goes on (it finishes the shots under way
// and waits at the next prompt). The words are made before the handler is installed; the handler only
// write()s them and exits, so it is safe wherever the loop was blocked.
static std::string g_interrupt_words;

static void on_interrupt(int) {
  [[maybe_unused]] const auto n = ::write(STDOUT_FILENO, g_interrupt_words.data(), g_interrupt_words.size());
  ::_exit(130);
}

static void leave_on_interrupt(const DaemonAddress& daemon) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // what was printed is out before the handler _exit()s
  const std::string socket = resolve_socket(daemon);
  const std::string f = socket.empty() || socket == resolve_socket({}) ? "flarerig" : "flarerig --socket " + socket;
  g_interrupt_words =
      "\n^C: session run stops here; the session goes on in flarerigd (it finishes the shots under way, then waits at "
      "the next prompt).\n"
      "  " +
      f +
      " pause            pause after this series (pause --now: at once)\n"
      "  " +
      f +
      " abort --reason R end the session (its shots are kept)\n"
      "  " +
      f + " session run --attach   answer its prompts again\n";
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
}

int run_session_interactive(const DaemonAddress& daemon, const std::optional<nlohmann::json>& plan) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  auto events = DaemonClient::connect(daemon);
  if (!events) return report_error(events.error());
  auto status = events->call("subscribe");
  if (!status) return report_error(status.error());
  if (plan) {
    status = client->call("start", {{"plan", *plan}});
    if (!status) return report_error(status.error());
  }
  leave_on_interrupt(daemon);
  return SessionRun(*client, *events).run(*status);
}

}  // namespace flarerig::cli
