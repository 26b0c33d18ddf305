<?xml version="1.0"?>
<!-- The CF standardized region list for the tests' CF checker (tests/test_cf.py): the
     results of granulargas name no region, so the list has no entry. -->
<standardized_region_list>
  <version_number>0</version_number>
  <date>none: a stand-in with no entry</date>
</standardized_region_list>
