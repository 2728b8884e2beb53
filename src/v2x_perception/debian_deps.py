"""Is ``tools/debian-packages.txt`` complete? A static check of everything the project uses.

A fresh Debian machine gets exactly the list (``tools/install-deps``) and what the list's packages
depend on; a machine that had something installed by hand hides a gap. So the check does not ask
"is it installed here" but "does the list bring it":

* :func:`python_uses`: every top-level module imported in ``src/``, ``test/``, ``scripts/`` and
  ``tools/`` (outside the standard library and the package itself),
* :func:`header_uses`: every ``#include <...>`` of the C++ sources,
* :func:`command_uses`: every command that the shell tools, the Makefile, the Python code (a
  literal ``subprocess`` / ``shutil.which`` argument) and the launch and rostest files (each
  ``<node>``'s package and executable, every switch case) run,

is resolved to a file on this machine (import path, include path, ``PATH``, ``rospack``), the file
to its Debian package (``dpkg -S``), and the package must be in the list, in the list's recursive
``Depends``/``Pre-Depends`` (``apt-cache depends --recurse``, no Recommends or Suggests), or part
of every Debian system (``Essential: yes`` or ``Priority: required``). What is not installed here
cannot be resolved and is a problem too. ``tools/optional-dependencies.txt`` is the one place for
what may be missing. Each :class:`Problem` names the thing, where it is used and what to add.

Run it as ``tools/check-debian-packages`` (exit status 1 on any problem); the test
``test/python/test_debian_packages.py`` runs it in ``make test``.
"""

import ast
import dataclasses
import glob
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
from typing import Dict, Iterable, List, Optional, Sequence, Set, Tuple

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE_LIST = os.path.join(REPO, "tools", "debian-packages.txt")
OPTIONAL_LIST = os.path.join(REPO, "tools", "optional-dependencies.txt")
OWN_PACKAGE = "v2x_perception"
#: The PATH every tool runs with (tools/common.sh puts /usr/bin first).
TOOLS_PATH = "/usr/bin:/bin:/usr/sbin:/sbin"

PYTHON_MODULE, HEADER, COMMAND, ROS_PACKAGE = "python-module", "header", "command", "ros-package"
KINDS = (PYTHON_MODULE, HEADER, COMMAND, ROS_PACKAGE)


@dataclasses.dataclass(frozen=True)
class Use:
    """One thing the project uses: ``kind`` (one of :data:`KINDS`), ``name``, ``where`` (file:line,
    repository-relative)."""

    kind: str
    name: str
    where: str


@dataclasses.dataclass
class Problem:
    """A use that the list does not bring. ``package``: the Debian package to add, where known."""

    use: Use
    reason: str
    package: Optional[str] = None

    def __str__(self):
        fix = ("add %s to tools/debian-packages.txt" % self.package if self.package else
               "install the Debian package that provides it (apt-file search), add that package "
               "to tools/debian-packages.txt, or declare it in tools/optional-dependencies.txt")
        return "%s %s (used in %s): %s; %s" % (self.use.kind, self.use.name, self.use.where,
                                               self.reason, fix)


# ---------------------------------------------------------------------------------------------
# The list, its dependency closure, the optional declarations

def read_list(path: str) -> List[str]:
    """Package names of a one-name-per-line file ('#' comments, blank lines ignored)."""
    names = []
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if line:
                names.append(line.split()[0])
    return names


def read_optional(path: str = OPTIONAL_LIST) -> Set[Tuple[str, str]]:
    """{(kind, name)} declared optional; an unknown kind is an error (a typo must not hide a gap)."""
    entries = set()
    with open(path) as f:
        for n, line in enumerate(f, 1):
            words = line.split("#", 1)[0].split()
            if not words:
                continue
            if len(words) != 2 or words[0] not in KINDS:
                raise ValueError("%s:%d: expected 'KIND NAME' with KIND one of %s, got %r"
                                 % (path, n, ", ".join(KINDS), line.strip()))
            entries.add((words[0], words[1]))
    return entries


def dependency_closure(packages: Sequence[str]) -> Set[str]:
    """``packages`` and everything they depend on, recursively (Depends and Pre-Depends; virtual
    packages count with every provider apt lists). Needs apt's cache, not the network."""
    out = subprocess.run(
        ["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests", "--no-conflicts",
         "--no-breaks", "--no-replaces", "--no-enhances"] + list(packages),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, check=False)
    closure = set(packages)
    for line in out.stdout.splitlines():
        # Top-level lines are the packages reached ("<virtual>" for virtual ones); indented lines
        # are their relations ("  Depends: name", "   |Depends: alt", "    provider").
        name = line.strip()
        if ":" in name:
            name = name.split(":", 1)[1].strip()
        name = name.strip("<>").split(":", 1)[0]
        if name:
            closure.add(name)
    return closure


def base_system() -> Set[str]:
    """Installed packages that every Debian system has (``Essential: yes``, ``Priority: required``)."""
    out = subprocess.run(["dpkg-query", "-W", "-f", "${Package}\t${Essential}\t${Priority}\n"],
                         stdout=subprocess.PIPE, text=True, check=True).stdout
    base = set()
    for line in out.splitlines():
        name, essential, priority = (line.split("\t") + ["", ""])[:3]
        if essential == "yes" or priority == "required":
            base.add(name)
    return base


def owners(paths: Iterable[str]) -> Dict[str, Set[str]]:
    """{path: Debian packages that own it} via ``dpkg -S`` (absent: owned by none). Also tries the
    resolved path and the merged-/usr twin (Debian 12 ships /bin/rm, PATH finds /usr/bin/rm)."""
    candidates = {}
    for p in paths:
        alts = [p, os.path.realpath(p)]
        for q in list(alts):
            for a, b in (("/usr/bin/", "/bin/"), ("/usr/sbin/", "/sbin/"), ("/usr/lib/", "/lib/")):
                if q.startswith(a):
                    alts.append(b + q[len(a):])
                elif q.startswith(b):
                    alts.append(a + q[len(b):])
        candidates[p] = list(dict.fromkeys(alts))
    queries = sorted({a for alts in candidates.values() for a in alts})
    found = {}
    if queries:
        out = subprocess.run(["dpkg-query", "-S"] + queries, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True).stdout
        for line in out.splitlines():
            if line.startswith("diversion by") or ": " not in line:
                continue
            pkgs, path = line.rsplit(": ", 1)
            found.setdefault(path, set()).update(p.strip().split(":")[0] for p in pkgs.split(","))
    return {p: set().union(*(found.get(a, set()) for a in alts)) for p, alts in candidates.items()}


# ---------------------------------------------------------------------------------------------
# Python imports

def _is_python_script(path: str) -> bool:
    try:
        with open(path, "rb") as f:
            first = f.readline()
    except OSError:
        return False
    return first.startswith(b"#!") and b"python" in first


def python_files(repo: str = REPO) -> List[str]:
    files = []
    for top in ("src", "test", "tools", "scripts"):
        for root, dirs, names in os.walk(os.path.join(repo, top)):
            dirs[:] = [d for d in dirs if d != "__pycache__"]
            for n in names:
                p = os.path.join(root, n)
                if n.endswith(".py") or ("." not in n and _is_python_script(p)):
                    files.append(p)
    return sorted(files)


def _local_module(name: str, path: str, repo: str) -> bool:
    """A module of the repository itself: beside the importing file, or in test/python (pytest's
    rootdir) or src/."""
    for d in {os.path.dirname(path), os.path.join(repo, "test", "python"), os.path.join(repo, "src")}:
        if os.path.exists(os.path.join(d, name + ".py")) or os.path.isdir(os.path.join(d, name)):
            return True
    return False


def python_uses(repo: str = REPO) -> List[Use]:
    stdlib = set(sys.stdlib_module_names) | {"__future__"}
    uses = []
    for path in python_files(repo):
        with open(path, "rb") as f:
            tree = ast.parse(f.read(), filename=path)
        rel = os.path.relpath(path, repo)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for full in names:
                top = full.split(".")[0]
                if top in stdlib or top == OWN_PACKAGE or _local_module(top, path, repo):
                    continue
                uses.append(Use(PYTHON_MODULE, top, "%s:%d" % (rel, node.lineno)))
    return uses


def python_module_file(name: str) -> Optional[str]:
    """The file or folder that ``import name`` would load, without importing it."""
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    if spec.origin and spec.origin not in ("built-in", "frozen") and os.path.exists(spec.origin):
        return spec.origin
    for loc in spec.submodule_search_locations or []:
        if os.path.isdir(loc):
            return loc
    return None


# ---------------------------------------------------------------------------------------------
# C++ headers

_INCLUDE = re.compile(r'^\s*#\s*include\s*<([^>]+)>', re.M)


def header_uses(repo: str = REPO) -> List[Use]:
    uses = []
    for top in ("src", "include", "test"):
        for path in sorted(glob.glob(os.path.join(repo, top, "**", "*"), recursive=True)):
            if not path.endswith((".cpp", ".hpp", ".h", ".cc")):
                continue
            with open(path, errors="replace") as f:
                text = f.read()
            rel = os.path.relpath(path, repo)
            for m in _INCLUDE.finditer(text):
                name = m.group(1).strip()
                if name.startswith(OWN_PACKAGE + "/"):
                    continue    # the package's own and generated message headers
                line = text.count("\n", 0, m.start()) + 1
                uses.append(Use(HEADER, name, "%s:%d" % (rel, line)))
    return uses


def compiler_include_dirs(compiler: str = "c++") -> List[str]:
    """The compiler's own ``#include <...>`` search list, then every folder directly under
    /usr/include (where -I adds pcl-1.x, eigen3, opencv4, ...)."""
    dirs = []
    exe = shutil.which(compiler, path=TOOLS_PATH)
    if exe:
        out = subprocess.run([exe, "-xc++", "-E", "-v", "-"], input="", text=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE).stderr
        inside = False
        for line in out.splitlines():
            if line.startswith("#include <...> search starts here"):
                inside = True
            elif line.startswith("End of search list"):
                inside = False
            elif inside:
                dirs.append(line.strip())
    dirs.append("/usr/include")
    dirs.extend(sorted(d for d in glob.glob("/usr/include/*") if os.path.isdir(d)))
    return list(dict.fromkeys(os.path.normpath(d) for d in dirs))


def header_file(name: str, dirs: Sequence[str]) -> Optional[str]:
    for d in dirs:
        p = os.path.join(d, name)
        if os.path.isfile(p):
            return p
    return None


# ---------------------------------------------------------------------------------------------
# Commands: shell tools, Makefile, Python subprocess calls, launch files

_SHELL_KEYWORDS = {"if", "then", "else", "elif", "fi", "do", "done", "while", "until", "esac",
                   "!", "{", "}", "time", "function"}
_SHELL_BUILTINS = {
    "source", ".", ":", "echo", "printf", "exit", "return", "set", "shopt", "export", "local",
    "read", "cd", "pwd", "test", "[", "true", "false", "eval", "trap", "wait", "kill", "shift",
    "unset", "declare", "readonly", "type", "builtin", "hash", "break", "continue", "let",
    "getopts", "umask", "jobs", "alias", "mapfile", "readarray", "pushd", "popd", "ulimit",
    "command", "exec"}
#: Commands (and the project's own tools/step) that run their arguments as a command, after
#: skipping this many leading arguments.
_WRAPPERS = {"step": 1, "exec": 0, "time": 0, "sudo": 0, "nohup": 0, "command": 0}
_OPERATORS = {";", "&&", "||", "|", "&", "(", ")", ";;", "|&", "\n"}
_REDIRECTS = {">", ">>", "<", "<<", "<<<", ">&", "<&", "&>", "&>>", ">|"}


def _strip_substitutions(text: str) -> Tuple[str, List[str]]:
    """``text`` with each ``$(...)`` replaced by a word, and the commands inside them."""
    inner = []
    text = re.sub(r"\$\(\([^()]*\)\)", "0", text)            # $(( arithmetic ))
    pattern = re.compile(r"\$\(([^()]*)\)")
    while True:
        m = pattern.search(text)
        if not m:
            return text, inner
        inner.append(m.group(1))
        text = text[:m.start()] + "SUBST" + text[m.end():]


def _shell_words(line: str) -> List[str]:
    line = line.replace("\\;", " ESCAPED_SEMICOLON ")       # find -exec ... \;
    lex = shlex.shlex(line, posix=True, punctuation_chars=";&|()<>")
    lex.whitespace_split = True
    lex.commenters = ""
    return list(lex)


def shell_commands(text: str, functions: Set[str] = frozenset()) -> List[Tuple[str, int]]:
    """[(command, line)] run by a shell script: the words in command position, without builtins,
    keywords, assignments, the script's functions, or variables (a variable assigned only string
    literals in the script counts with each of them)."""
    functions = set(functions) | set(re.findall(r"^\s*(?:function\s+)?([\w.-]+)\s*\(\)", text, re.M))
    literal_vars: Dict[str, List[str]] = {}
    for name, value in re.findall(r"""(?:^|[\s;&|])(\w+)=("[^"$`]*"|'[^']*'|[^\s"'$`;&|()]*)(?=[\s;&|]|$)""",
                                  text, re.M):
        literal_vars.setdefault(name, []).append(value.strip("\"'"))
    found = []
    lines = text.split("\n")
    pending = ""
    start = 0
    heredoc = None
    for n, raw in enumerate(lines, 1):
        if heredoc is not None:           # a here-document's body is data, not commands
            if raw.strip() == heredoc:
                heredoc = None
            continue
        if not pending:
            start = n
        stripped = raw.strip()
        if not pending and (not stripped or stripped.startswith("#")):
            continue
        line = pending + raw
        if line.endswith("\\"):
            pending = line[:-1] + " "
            continue
        stripped_line, subs = _strip_substitutions(line)
        try:
            words = _shell_words(stripped_line)
        except ValueError:          # an open quote: the command goes on on the next line
            pending = line + "\n"
            continue
        if words.count("(") > words.count(")"):      # an array or subshell goes on
            pending = line + " "
            continue
        pending = ""
        m = re.search(r"<<-?\s*['\"]?(\w+)['\"]?", line)
        if m:
            heredoc = m.group(1)
        for s in subs:
            found.extend((c, start) for c, _ in shell_commands(s, functions))
        found.extend((c, start) for c in _command_words(words, functions, literal_vars))
    return found


def _command_words(words, functions, literal_vars):
    out = []
    at_cmd, skip, mode = True, 0, None       # mode: None, "for", "case", "pattern", "test"
    i = 0
    while i < len(words):
        w = words[i]
        i += 1
        if w.startswith("#"):
            break                          # a comment
        if mode == "for":
            if w in (";", "do", "\n"):
                mode, at_cmd = None, True
            continue
        if mode == "case":
            if w == "in":
                mode = "pattern"
            continue
        if mode == "pattern":
            if w == "esac":
                mode, at_cmd = None, False
            elif w == ")":
                mode, at_cmd = None, True
            continue
        if mode == "test":
            if w == "]]":
                mode, at_cmd = None, False
            continue
        if w in _OPERATORS or w.endswith(";;"):
            at_cmd, skip = True, 0
            if w == ";;":
                mode = "pattern"
            continue
        if w in _REDIRECTS or re.fullmatch(r"\d*[<>]+&?", w):
            i += 1                         # the redirection's target
            continue
        if not at_cmd:
            continue
        if skip:
            skip -= 1
            continue
        if w in ("for", "select"):
            mode = "for"
            continue
        if w == "case":
            mode = "case"
            continue
        if w == "[[":
            mode = "test"
            continue
        if re.fullmatch(r"\w+(\[[^]]*\])?\+?=", w) and i < len(words) and words[i] in ("(", "()"):
            if words[i] == "()":
                i += 1
            else:                                                        # name=(array)
                i = words.index(")", i) + 1 if ")" in words[i:] else len(words)
            continue
        if w in _SHELL_KEYWORDS or re.fullmatch(r"\w+(\[[^]]*\])?\+?=.*", w, re.S) \
                or re.fullmatch(r"\d+", w):
            continue
        if w.startswith("$"):
            var = re.fullmatch(r"\$\{?(\w+)\}?", w)
            values = literal_vars.get(var.group(1)) if var else None
            if values:
                out.extend(v.split()[0] for v in values if v.strip())
                at_cmd = any(not v.strip() for v in values)
            else:
                at_cmd = False
            continue
        base = os.path.basename(w)
        if base in _WRAPPERS:
            if w not in _SHELL_BUILTINS and w not in functions and "/" not in w:
                out.append(w)
            skip = _WRAPPERS[base]
            continue
        if w in functions or w in _SHELL_BUILTINS:
            at_cmd = False
            continue
        if not ("/" in w and not w.startswith("/")):   # not a file of the repository
            out.append(w)
        at_cmd = False
    return out


def shell_files(repo: str = REPO) -> List[str]:
    files = [os.path.join(repo, ".ci", "run")]
    for p in sorted(glob.glob(os.path.join(repo, "tools", "*"))):
        if os.path.isfile(p) and not p.endswith((".py", ".txt")) and not _is_python_script(p):
            files.append(p)
    return [f for f in files if os.path.isfile(f)]


def makefile_commands(text: str, functions: Set[str]) -> List[Tuple[str, int]]:
    found = []
    for n, line in enumerate(text.split("\n"), 1):
        if not line.startswith("\t"):
            continue
        line = re.sub(r"\$\((\w+)\)", "x", line.strip().lstrip("@-+"))   # make variables
        found.extend((c, n) for c, _ in shell_commands(line, functions))
    return found


_RUNNERS = {"run", "Popen", "call", "check_call", "check_output", "which", "execvp", "execlp",
            "system"}


def python_commands(path: str) -> List[Tuple[str, int]]:
    """Literal commands of ``subprocess.*`` / ``os.exec*`` / ``shutil.which`` calls."""
    with open(path, "rb") as f:
        tree = ast.parse(f.read(), filename=path)
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call) or not node.args:
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
        if name not in _RUNNERS:
            continue
        first = node.args[0]
        if isinstance(first, (ast.List, ast.Tuple)) and first.elts:
            first = first.elts[0]
        if isinstance(first, ast.Constant) and isinstance(first.value, str) and first.value:
            word = first.value.split()[0] if name == "system" else first.value
            found.append((word, node.lineno))
    return found


def command_uses(repo: str = REPO) -> List[Use]:
    uses = []
    common = os.path.join(repo, "tools", "common.sh")
    with open(common) as f:
        shared_functions = set(re.findall(r"^\s*(?:function\s+)?([\w.-]+)\s*\(\)", f.read(), re.M))
    for path in shell_files(repo):
        with open(path) as f:
            text = f.read()
        rel = os.path.relpath(path, repo)
        uses.extend(Use(COMMAND, c, "%s:%d" % (rel, n))
                    for c, n in shell_commands(text, shared_functions))
    makefile = os.path.join(repo, "Makefile")
    with open(makefile) as f:
        uses.extend(Use(COMMAND, c, "Makefile:%d" % n)
                    for c, n in makefile_commands(f.read(), shared_functions))
    for path in python_files(repo):
        rel = os.path.relpath(path, repo)
        uses.extend(Use(COMMAND, c, "%s:%d" % (rel, n)) for c, n in python_commands(path))
    return uses


def launch_uses(repo: str = REPO) -> Tuple[List[Tuple[Use, str]], List[Use]]:
    """([(use, executable path)] of every node and test that a launch or rostest file starts, in
    its default case and with each switch on; [uses whose package or executable is not found])."""
    import roslib.packages
    import rospkg
    from v2x_perception import launch_check
    resolved, unresolved = [], []
    files = sorted(glob.glob(os.path.join(repo, "launch", "*.launch")) +
                   glob.glob(os.path.join(repo, "test", "rostest", "*.test")))
    resolver = launch_check._Resolver()
    if resolver.package_path(OWN_PACKAGE) is None:
        raise RuntimeError("rospack does not find %s: build and source the workspace first "
                           "(make build; source build/ws/devel/setup.bash)" % OWN_PACKAGE)
    for path in files:
        rel = os.path.relpath(path, repo)
        for case in launch_check.launch_cases(path):
            label = "%s [%s]" % (rel, case.label.split("[", 1)[1][:-1])
            try:
                config = launch_check.load_config(case.path, case.args)
            except rospkg.ResourceNotFound as exc:      # $(find pkg) of a missing package
                first = str(exc).split("\n", 1)[0]
                unresolved.append(Use(ROS_PACKAGE, first.rsplit(": ", 1)[-1].strip(), label))
                continue
            # Other load errors are test_launch_files.py's business.
            except Exception:  # noqa: BLE001
                continue
            for node in list(config.nodes) + list(config.tests):
                pkgs = [(node.package, node.type)]
                words = (node.args or "").split()
                if node.package == "nodelet" and len(words) >= 2 and "/" in words[1] \
                        and words[0] in ("load", "standalone"):
                    pkgs.append((words[1].split("/", 1)[0], None))
                for pkg, exe in pkgs:
                    if pkg == OWN_PACKAGE:
                        continue
                    use = Use(ROS_PACKAGE, pkg if exe is None else "%s/%s" % (pkg, exe), label)
                    where = resolver.package_path(pkg)
                    if where is not None and exe is not None:
                        found = roslib.packages.find_node(pkg, exe, rospack=resolver.rospack)
                        where = found[0] if found else None
                    elif where is not None:
                        where = os.path.join(where, "package.xml")
                    if where is None:
                        unresolved.append(use)
                    else:
                        resolved.append((use, where))
    return resolved, unresolved


# ---------------------------------------------------------------------------------------------
# The check

def check(package_list: str = PACKAGE_LIST, repo: str = REPO,
          optional_list: str = OPTIONAL_LIST) -> List[Problem]:
    """Every problem of ``package_list`` for the code in ``repo`` ([] = complete)."""
    listed = read_list(package_list)
    optional = read_optional(optional_list)
    allowed = dependency_closure(listed) | base_system()

    located: List[Tuple[Use, Optional[str]]] = []
    for use in python_uses(repo):
        located.append((use, python_module_file(use.name)))
    dirs = compiler_include_dirs()
    for use in header_uses(repo):
        located.append((use, header_file(use.name, dirs)))
    for use in command_uses(repo):
        exe = use.name if use.name.startswith("/") else shutil.which(
            use.name, path=TOOLS_PATH + os.pathsep + os.environ.get("PATH", ""))
        located.append((use, exe))
    resolved, unresolved = launch_uses(repo)
    located.extend(resolved)
    located.extend((use, None) for use in unresolved)

    def is_optional(use):
        return (use.kind, use.name.split("/")[0]) in optional or (use.kind, use.name) in optional

    located = [(u, p) for u, p in located if not is_optional(u)]
    own = (repo, os.path.realpath(repo))
    located = [(u, p) for u, p in located if p is None or not os.path.realpath(p).startswith(own)]
    owner = owners(p for _, p in located if p)
    problems = []
    for use, path in located:
        if path is None:
            problems.append(Problem(use, "not found on this machine"))
            continue
        pkgs = owner.get(path, set())
        if not pkgs:
            problems.append(Problem(use, "%s belongs to no Debian package (installed by hand?)"
                                    % path))
        elif not pkgs & allowed:
            pkg = sorted(pkgs)[0]
            problems.append(Problem(use, "%s is in %s, which neither the list nor its Depends "
                                    "bring" % (path, " / ".join(sorted(pkgs))), pkg))
    return _dedupe(problems)


def _dedupe(problems: List[Problem]) -> List[Problem]:
    """One problem per (kind, name, package), with every place it is used."""
    groups: Dict[Tuple[str, str, Optional[str]], List[Problem]] = {}
    for p in problems:
        groups.setdefault((p.use.kind, p.use.name, p.package), []).append(p)
    out = []
    for (kind, name, pkg), ps in groups.items():
        places = list(dict.fromkeys(p.use.where for p in ps))
        where = ", ".join(places[:3]) + (" and %d more" % (len(places) - 3) if len(places) > 3 else "")
        out.append(Problem(Use(kind, name, where), ps[0].reason, pkg))
    return sorted(out, key=lambda p: (p.use.kind, p.use.name))


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description="Check that tools/debian-packages.txt brings every "
                                 "module, header, command and ROS package the project uses.")
    ap.add_argument("--list", default=PACKAGE_LIST, help="package list (default: %(default)s)")
    args = ap.parse_args(argv)
    problems = check(args.list)
    for p in problems:
        print(p)
    n = len(read_list(args.list))
    print("%s: %s" % (os.path.relpath(args.list), "complete (%d packages)" % n if not problems
                      else "%d problem(s)" % len(problems)))
    return 1 if problems else 0
