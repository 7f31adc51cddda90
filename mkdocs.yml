site_name: ics-lab
site_description: A research workbench for the Interactive Classifier System, an XCS that a teacher can teach at any time
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - toc.follow
markdown_extensions:
  - toc:
      permalink: true
  - attr_list  # an image's width: ![...](pictures/x.png){ width="45%" }
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Running a task: running.md
  - The XCS learner: xcs.md
  - The Interactive Classifier System: ics.md
  - "Woods2: the paper's experiment and the teaching study": woods2.md
  - "The simulated robot: wall following": wall-following.md
  - Rules as knowledge: rules.md
  - Several robots in one arena, soccer: multi-robot.md
  - A person teaches: teaching.md
  - Recording a run, live: recording.md
  - Comparing teachers: comparing.md
  - Same seed, same numbers: reproducibility.md
  - Speed: speed.md
  - Working on ics-lab: development.md
