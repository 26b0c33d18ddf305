<?xml version="1.0"?>
<!-- The CF area type table for the tests' CF checker (tests/test_cf.py): the results of
     granulargas have no area_type, so the table has no entry. -->
<area_type_table>
  <version_number>0</version_number>
  <date>none: a stand-in with no entry</date>
</area_type_table>
