unit_tests = {
  'model' : [core_dep],
}
foreach name, deps : unit_tests
  t = executable('test_' + name, 'unit/test_' + name + '.c', dependencies : deps,
    include_directories : inc)
  test(name, t, suite : 'unit', timeout : 120)
endforeach
