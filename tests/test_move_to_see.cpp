
TEST_CASE("move-to-see: the vine loop's controller name round-trips", "[mts][vine]") {
  CHECK(parse_vine_controller("move-to-see") == VineController::move_to_see);
  CHECK(std::string(to_string(VineController::move_to_see)) == "move-to-see");
  VineLoopConfig cfg;
  cfg.mts_spacing = 0.0;
  CHECK(cfg.validate().find("mts_spacing") != std::string::npos);
}
