# broken: not YAML at all
name: not_yaml
parts: [../../parts/block.yaml
layout: ../../layouts/paper_cell.yaml
