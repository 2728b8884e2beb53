"""``rostest.rosrun`` that keeps skipped tests visible in the results.

rosunit's XML runner writes a skipped unittest as a plain (passed) test case, so a rostest whose
data is missing would look green. This runs the suite the same way, then marks the skipped cases
with ``<skipped message="..."/>`` in the result file, as JUnit readers expect.
"""
import sys
import unittest
import xml.etree.ElementTree as ET

XML_OUTPUT_FLAG = "--gtest_output=xml:"


def _mark_skipped(result_file, skipped):
    if not result_file or not skipped:
        return
    tree = ET.parse(result_file)
    reasons = {(type(test).__module__ + "." + type(test).__name__, test._testMethodName): reason
               for test, reason in skipped}
    for case in tree.getroot().iter("testcase"):
        reason = reasons.get((case.get("classname"), case.get("name")))
        if reason is not None and case.find("skipped") is None:
            ET.SubElement(case, "skipped", message=reason)
    tree.getroot().set("skipped", str(len(skipped)))
    tree.write(result_file, encoding="utf-8", xml_declaration=True)


def rosrun(package, test_name, test_case, sysargs=None):
    """Drop-in for ``rostest.rosrun(package, test_name, TestCase)``."""
    import rosunit
    import rospy

    sysargs = sys.argv if sysargs is None else sysargs
    result_file = next((a[len(XML_OUTPUT_FLAG):] for a in sysargs if a.startswith(XML_OUTPUT_FLAG)), None)
    suite = unittest.TestLoader().loadTestsFromTestCase(test_case)
    if "--text" in sysargs:
        result = unittest.TextTestRunner(verbosity=2).run(suite)
    else:
        result = rosunit.create_xml_runner(package, test_name, result_file).run(suite)
        _mark_skipped(result_file, result.skipped)
    for test, reason in result.skipped:
        print("[SKIPPED] %s: %s" % (test.id(), reason))
    rosunit.print_unittest_summary(result)
    rospy.signal_shutdown("test complete")
    if not result.wasSuccessful():
        sys.exit(1)
