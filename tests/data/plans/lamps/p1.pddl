(define (problem lamps-1)
  (:domain lamps)
  (:objects kitchen - room s1 s2 - switch a b - lamp c - bulb)
  (:init
    (in a hall) (in b kitchen) (in c kitchen)
    (wired s1 a) (wired s1 b) (wired s2 c)
    (on a) (fresh b)
    (= (presses) 0) (= (charge b) 3))
  (:goal (and (lit kitchen) (not (on a)) (fresh b) (dark hall))))
