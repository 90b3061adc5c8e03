"""Statically stable quadruped crawl (thesis ch. 3): block terrain, the crawl gait, ZMP evaluation."""
