<?xml version="1.0"?>
<!-- The CF standard name table for the tests' CF checker (tests/test_cf.py), which cannot
     download the real one here: the results of granulargas use no standard_name (their
     quantities are reduced, and none is in the CF table), so the table has no entry. -->
<standard_name_table>
  <version_number>0</version_number>
  <last_modified>none: a stand-in with no entry</last_modified>
</standard_name_table>
