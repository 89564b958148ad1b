;; A tiny ADL domain for the validator's tests: conditional effects under
;; forall (evaluated in the state before the action), delete-and-add of the
;; same atom (the add wins), derived predicates with negation (stratified),
;; numeric fluents, disjunctive and implicative preconditions, subtypes.
(define (domain lamps)
  (:requirements :adl :derived-predicates :numeric-fluents)
  (:types room switch lamp - object
          bulb - lamp)
  (:constants hall - room)
  (:predicates
    (in ?l - lamp ?r - room)
    (wired ?s - switch ?l - lamp)
    (on ?l - lamp)
    (fresh ?l - lamp)
    (lit ?r - room)
    (dark ?r - room))
  (:functions (presses) (charge ?l - lamp))

  (:derived (lit ?r - room) (exists (?l - lamp) (and (in ?l ?r) (on ?l))))
  (:derived (dark ?r - room) (not (lit ?r)))

  ;; Flip every lamp wired to the switch.
  (:action toggle
    :parameters (?s - switch)
    :precondition (exists (?l - lamp) (wired ?s ?l))
    :effect (and
      (forall (?l - lamp) (when (and (wired ?s ?l) (on ?l)) (not (on ?l))))
      (forall (?l - lamp) (when (and (wired ?s ?l) (not (on ?l))) (on ?l)))
      (increase (presses) 1)))

  ;; Deletes and adds the same atom: it stays true.
  (:action renew
    :parameters (?l - lamp)
    :precondition (or (fresh ?l) (on ?l))
    :effect (and (not (fresh ?l)) (fresh ?l)))

  ;; Light a lamp in a dark room, spending charge.
  (:action boost
    :parameters (?l - lamp ?r - room)
    :precondition (and (in ?l ?r) (>= (charge ?l) 2) (dark ?r))
    :effect (and (on ?l) (decrease (charge ?l) 2)))

  (:action unplug
    :parameters (?l - bulb)
    :precondition (imply (on ?l) (fresh ?l))
    :effect (not (on ?l))))
