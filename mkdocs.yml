site_name: spotlight
site_description: Robotic scene understanding through interaction and affordance detection
repo_url: ""
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Installation: installation.md
  - Tutorial — the simulator: tutorial-simulator.md
  - Capabilities:
      - Detector: detect.md
      - Training: training.md
      - Model card: model-card.md
      - Box refinement: bbox-refinement.md
      - Pose: pose.md
      - Affordance: affordance.md
      - VLM servers: vlm-servers.md
      - Scene graph: scene-graph.md
      - Doors and drawers: articulated.md
      - Simulator: simulator.md
      - Spot: spot.md
  - How-tos:
      - Use your own YOLOv8 weights: howto/own-weights.md
      - Connect a VLM: howto/connect-vlm.md
      - Write a Robot adapter: howto/robot-adapter.md
      - Build a scene graph from your scan: howto/scene-graph-from-scan.md
      - Test your code with synthetic inputs: testing.md
  - Results: results.md
  - Reliability: reliability.md
  - Conventions: conventions.md
  - Design: design.md
  - API reference:
      - spotlight: api/spotlight.md
      - detect: api/detect.md
      - bbox_refine: api/bbox_refine.md
      - pose and lifting: api/pose.md
      - affordance: api/affordance.md
      - scene_graph and explore: api/scene_graph.md
      - articulated: api/articulated.md
      - robot: api/robot.md
      - sim: api/sim.md
      - pipeline and eval: api/pipeline.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            members_order: source
            show_root_heading: true
            show_if_no_docstring: false
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
