    <root BTCPP_format="4">
      <BehaviorTree ID="ROOT">
        <AlwaysSuccess/>
      </BehaviorTree>
    </root>
