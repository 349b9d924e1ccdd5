# The documentation's figures: README's results tables are the head of docs/results.md (scripts/bench.sh).
find_program(DISCERN_DOCS_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME docs_readme_figures_in_results
         COMMAND ${DISCERN_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/readme_results_check.py --root ${PROJECT_SOURCE_DIR})
# The check finds README's figures and names one that docs/results.md lacks (so the test above can fail).
add_test(NAME docs_readme_check_names_missing_figures
         COMMAND ${DISCERN_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/readme_results_check.py --root ${PROJECT_SOURCE_DIR}
                 --self-test)
set_tests_properties(docs_readme_figures_in_results docs_readme_check_names_missing_figures
                     PROPERTIES TIMEOUT 30 LABELS docs)
