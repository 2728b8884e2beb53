#!/usr/bin/python3
"""Counts the JUnit XML results under build/test-results and prints the closing summary line.

Exits non-zero when any test failed or when no test ran at all.
"""
import glob
import os
import sys
import xml.etree.ElementTree as ET


def count_file(path):
    passed = failed = skipped = 0
    failures = []
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        return 0, 1, 0, ["%s: unreadable result file (%s)" % (path, exc)]
    for case in root.iter("testcase"):
        name = "%s.%s" % (case.get("classname", "?"), case.get("name", "?"))
        if case.find("failure") is not None or case.find("error") is not None:
            failed += 1
            failures.append(name)
        elif case.find("skipped") is not None:
            skipped += 1
        else:
            passed += 1
    return passed, failed, skipped, failures


def main(results):
    files = sorted(glob.glob(os.path.join(results, "gtest", "*.xml")) +
                   glob.glob(os.path.join(results, "pytest", "*.xml")) +
                   # rostest writes one rosunit-*.xml per test node with its test cases; the
                   # rostest-*.xml wrapper repeats them, so it is not counted.
                   glob.glob(os.path.join(results, "rostest", "**", "rosunit-*.xml"), recursive=True))
    passed = failed = skipped = 0
    failures = []
    for path in files:
        p, f, s, names = count_file(path)
        passed, failed, skipped = passed + p, failed + f, skipped + s
        failures += names
    # A failed rostest whose test nodes reported no failing case (crash, time limit, a node
    # that never started) still counts as one failure.
    crashed = os.path.join(results, "rostest", "failed-runs.txt")
    if os.path.exists(crashed):
        for launch in open(crashed).read().split():
            reported = 0
            for test in ET.parse(launch).getroot().iter("test"):
                for path in glob.glob(os.path.join(results, "rostest", "**", "rosunit-%s.xml" % test.get(
                        "test-name")), recursive=True):
                    reported += count_file(path)[1]
            if not reported:
                failed += 1
                failures.append("rostest %s (did not complete)" % os.path.basename(launch))
    for name in failures:
        print("FAILED: %s" % name)
    line = "%d passed, %d failed" % (passed, failed)
    if skipped:
        line += ", %d skipped" % skipped
    print(line)
    if passed + failed == 0:
        print("no test ran", file=sys.stderr)
        return 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build/test-results"))
