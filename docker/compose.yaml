# The built-in demo scenario as two services on their own network: the SITL (JSBSim + the
# ArduPlane-like autopilot) and the companion. Run from the project's root:
#
#   docker compose -f docker/compose.yaml up --build
#
# A ground station on the host talks to the SITL through the published UDP port 14550:
# MAVProxy `mavproxy.py --master udpout:127.0.0.1:14550`, or in QGroundControl a UDP comm link
# with target host 127.0.0.1:14550. Logs (truth log, tlog, planner log) land in the `logs`
# volume: `docker compose -f docker/compose.yaml cp fly:/logs ./swerve-logs`.
name: swerve

services:
  sitl:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: swerve:latest
    command:
      - sitl
      - demo
      - --speedup
      - "1"
      - --mavlink
      - udpin:0.0.0.0:14550
      - --mavlink
      - udpout:fly:14560
      - --truth
      - /logs/truth.jsonl
    ports:
      - "14550:14550/udp"
    volumes:
      - logs:/logs
    networks:
      - swerve
    healthcheck:
      # healthy once the truth log is being written (the simulation is stepping)
      test: ["CMD", "python", "-c", "import os, sys; sys.exit(0 if os.path.getsize('/logs/truth.jsonl') > 0 else 1)"]
      interval: 5s
      timeout: 3s
      retries: 6
      start_period: 10s

  fly:
    image: swerve:latest
    command:
      - fly
      - --connect
      - udpin:0.0.0.0:14560
      - --scenario
      - demo
      - --takeover
      - --preplan
      - --log-dir
      - /logs
    volumes:
      - logs:/logs
    networks:
      - swerve
    depends_on:
      sitl:
        condition: service_started
    healthcheck:
      # healthy once the companion has applied a replan (its planner log has a line)
      test: ["CMD", "python", "-c", "import os, sys; sys.exit(0 if os.path.getsize('/logs/planner.jsonl') > 0 else 1)"]
      interval: 5s
      timeout: 3s
      retries: 12
      start_period: 20s

networks:
  swerve: {}

volumes:
  logs: {}
